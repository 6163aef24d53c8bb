"""Simulated camera: frames of the simulated rig, made only when the triggerbox emulator pulses.

Why it exists: the recorder, the CLI and the TUI must be exercised end to end
without hardware, and the simulator must obey the rules a real camera obeys
so that tests mean something: no frame before ``arm()``, one frame per rising
edge on the trigger input (no pulse, no frame), an acquisition counter that
restarts at 1 on ``arm()``, a bounded on-camera/driver queue that overflows
when the host does not keep up, and a timeout from ``get_frame`` when no
trigger comes. Faults can be injected (:class:`SimFaults`): frames lost in
transport (counter advances), triggers the camera misses (counter does not
advance), late delivery, a camera that goes silent, and a camera that is
unplugged mid-trial; and timestamps that lie (late or early trigger stamps,
jitter up to a whole period), which must never move a frame (counter first).

The pulse listener runs in the emulator's thread, so it only queues
(counter, pulse, time); pixels are produced in ``get_frame`` in the capture
thread. With ``prerender=K`` the first K frames are rendered at ``arm()`` and
replayed cyclically (frame of pulse p = bank[p % K]), so rendering cost does
not count in benchmarks. Rendering live (~10 ms a 2048x700 frame) cannot keep
up with 250 Hz x 4 cameras; since render time is not a property of a camera,
``queue_frames=None`` (unbounded) lets such a trial lag instead of lose frames.
A bounded queue models the driver's buffer (``api_skipped`` when it overflows).
"""
from __future__ import annotations

import collections
import dataclasses
import threading
import time
from typing import Callable, Protocol

import numpy as np

from labrig.acquire.camera import Camera, CameraSettings, Capabilities, FrameMeta, TriggerMode
from labrig.acquire.sensor_timing import timing_for
from labrig.errors import DeviceDisconnectedError, DeviceTimeoutError


class FrameSource(Protocol):
    width: int
    height: int

    def render_bayer(self, c: int, f: int) -> np.ndarray: ...


class PulseSource(Protocol):
    def add_pulse_listener(self, fn: Callable[[int, float], None]) -> None: ...

    def remove_pulse_listener(self, fn: Callable[[int, float], None]) -> None: ...


@dataclasses.dataclass
class SimFaults:
    """Faults to inject; pulse numbers count the pulses this camera saw since arm() (0-based)."""
    drop: frozenset[int] = frozenset()             # lost in transport: counter advances, no frame
    missed_triggers: frozenset[int] = frozenset()  # camera ignores the edge: counter does not advance
    late: dict[int, float] = dataclasses.field(default_factory=dict)  # pulse -> extra delay (s)
    ts_shift: dict[int, float] = dataclasses.field(default_factory=dict)  # pulse -> timestamp late (+) / early (-) (s)
    ts_jitter_s: float = 0.0                       # timestamps jitter uniformly by up to this much (s)
    ts_seed: int = 0
    stop_after: int | None = None                  # from this pulse on, no frames (get_frame times out)
    disconnect_at: int | None = None               # at this pulse the camera is unplugged

    def __post_init__(self):
        self.drop = frozenset(self.drop)
        self.missed_triggers = frozenset(self.missed_triggers)


@dataclasses.dataclass
class _Pending:
    counter: int
    pulse: int
    t: float
    ready_at: float


class SimCamera(Camera):
    """One camera of a :class:`labrig.sim.SimRig` (or any FrameSource), triggered by a PulseSource."""

    BACKEND = "sim"
    CAPS = Capabilities(hardware_trigger=True, software_trigger=True, free_run=True, roi=True,
                        sensor_size=(2048, 700), first_counter=1, hardware_timestamps=True,
                        skipped_frame_counters=True, max_rate_hz=1000.0)

    def __init__(self, name: str, index: int, source: FrameSource, pulses: PulseSource | None = None, *,
                 bayer: str = "RGGB", side: str = "right", serial: str = "", faults: SimFaults | None = None,
                 prerender: int | None = None, queue_frames: int | None = 64, free_run_hz: float = 30.0,
                 cam_clock_offset: float = 0.0, clock: Callable[[], float] = time.time):
        self.CAPS = dataclasses.replace(SimCamera.CAPS, sensor_size=(int(source.width), int(source.height)))
        super().__init__(name, bayer=bayer, side=side, serial=serial or f"SIM{index:04d}", clock=clock)
        if prerender is not None and prerender < 1:
            raise ValueError(f"prerender must be >= 1 frames or None, got {prerender}")
        if queue_frames is not None and queue_frames < 1:
            raise ValueError(f"queue_frames must be >= 1 or None (unbounded), got {queue_frames}")
        self.index, self.source, self.pulses = index, source, pulses
        self.faults = faults or SimFaults()
        self.prerender, self.queue_frames, self.free_run_hz = prerender, queue_frames, free_run_hz
        self.cam_clock_offset = cam_clock_offset
        self._cv = threading.Condition()
        self._queue: collections.deque[_Pending] = collections.deque()
        self._bank: np.ndarray | None = None
        self._bank_key = None
        self._free_thread: threading.Thread | None = None
        self._free_running = False
        self.sensor_model = "MQ022CG-CM"      # the paper's rig: xiQ MQ022 timing (missed triggers when too fast)
        self._timing = timing_for(self.sensor_model)
        self._reset_counts()
        self._rng = np.random.default_rng(self.faults.ts_seed)
        self._listening = False
        self.unplugged = False

    def _reset_counts(self) -> None:
        self._seen = 0          # pulses seen since arm
        self._busy_until = float("-inf")   # sensor exposing/reading out until this trigger time
        self._counter = 0       # acquisition counter (first frame = 1)
        self.counts = {"transport_skipped": 0, "api_skipped": 0, "missed_triggers": 0,
                       "transport_transferred": 0}

    # ---- hooks
    def _open(self) -> None:
        if self.unplugged:
            raise DeviceDisconnectedError(f"sim camera {self.name} is unplugged")
        if self.pulses is not None and not self._listening:
            self.pulses.add_pulse_listener(self._on_pulse)
            self._listening = True

    def _configure(self, settings: CameraSettings) -> None:
        self._bank = None

    def _set_trigger(self, mode: TriggerMode) -> None:
        pass

    def _arm(self) -> None:
        if self.unplugged:
            raise DeviceDisconnectedError(f"sim camera {self.name} is unplugged")
        self._prepare_bank()
        with self._cv:
            self._queue.clear()
            self._reset_counts()
        if self.trigger_mode == "free_run":
            self._free_running = True
            self._free_thread = threading.Thread(target=self._free_run, name=f"sim-freerun-{self.name}",
                                                 daemon=True)
            self._free_thread.start()

    def _prepare_bank(self) -> None:
        if self.prerender is None:
            return
        key = (self.settings.roi, self.prerender)
        if self._bank is not None and self._bank_key == key:
            return
        bank = np.empty((self.prerender, self.height, self.width), np.uint8)
        for f in range(self.prerender):
            self._render_into(bank[f], f)
        self._bank, self._bank_key = bank, key

    def _render_into(self, out: np.ndarray, f: int) -> None:
        r = self.settings.roi
        full = self.source.render_bayer(self.index, f % getattr(self.source, "n_frames", 1 << 62))
        np.copyto(out, full[r.offset_y:r.offset_y + r.height, r.offset_x:r.offset_x + r.width])

    def _on_pulse(self, index: int, t: float) -> None:
        """Trigger input rising edge (called from the emulator's thread)."""
        if self.state != "armed" or self.trigger_mode != "hardware":
            return
        self._accept_trigger(t)

    def _accept_trigger(self, t: float) -> None:
        if self.state == "closed":
            return
        with self._cv:
            n = self._seen
            self._seen += 1
            f = self.faults
            if f.disconnect_at is not None and n >= f.disconnect_at:
                self.unplugged = True
                self._cv.notify_all()
                return
            if n in f.missed_triggers or (self.trigger_mode == "hardware" and t < self._busy_until):
                self.counts["missed_triggers"] += 1    # busy sensor: the counter does not advance
                return
            if self._timing is not None:
                self._busy_until = t + self._timing.min_period_us(self.settings.exposure_us, self.height) * 1e-6
            self._counter += 1
            if n in f.drop:
                self.counts["transport_skipped"] += 1
                return
            if f.stop_after is not None and n >= f.stop_after:
                return
            if self.queue_frames is not None and len(self._queue) >= self.queue_frames:
                self.counts["api_skipped"] += 1   # driver queue full: the host did not keep up
                return
            self.counts["transport_transferred"] += 1
            delay = f.late.get(n, 0.0)
            stamp = t + f.ts_shift.get(n, 0.0)
            if f.ts_jitter_s:
                stamp += float(self._rng.uniform(-f.ts_jitter_s, f.ts_jitter_s))
            self._queue.append(_Pending(self._counter, n, stamp, time.monotonic() + delay))
            self._cv.notify_all()

    def _get_frame(self, out: np.ndarray, timeout_s: float) -> FrameMeta:
        deadline = time.monotonic() + timeout_s
        with self._cv:
            while True:
                if self.unplugged:
                    raise DeviceDisconnectedError(f"sim camera {self.name} was unplugged")
                now = time.monotonic()
                if self._queue and self._queue[0].ready_at <= now:
                    item = self._queue.popleft()
                    break
                if now >= deadline:
                    raise DeviceTimeoutError(f"sim camera {self.name}: no frame within {timeout_s:.3f} s "
                                             "(no trigger?)")
                wait = deadline - now
                if self._queue:
                    wait = min(wait, max(0.0, self._queue[0].ready_at - now))
                self._cv.wait(wait)
        if self._bank is not None:
            np.copyto(out, self._bank[item.pulse % len(self._bank)])
        else:
            self._render_into(out, item.pulse)
        return FrameMeta(counter=item.counter, cam_timestamp=item.t + self.cam_clock_offset,
                         host_time=self.clock(), frame_number=item.counter, width=self.width,
                         height=self.height)

    def _trigger_software(self) -> None:
        self._accept_trigger(time.monotonic())

    def _free_run(self) -> None:
        period = 1.0 / self.free_run_hz
        nxt = time.monotonic()
        while self._free_running and not self.unplugged:
            self._accept_trigger(time.monotonic())
            nxt += period
            time.sleep(max(0.0, nxt - time.monotonic()))

    def _stop(self) -> None:
        self._free_running = False
        t = self._free_thread
        if t is not None:
            t.join(timeout=1.0)
            self._free_thread = None

    def _read_counters(self) -> dict[str, int]:
        return dict(self.counts)

    def _close(self) -> None:
        if self._listening and self.pulses is not None:
            try:
                self.pulses.remove_pulse_listener(self._on_pulse)
            except ValueError:
                pass
            self._listening = False

    # ---- test helpers (fault injection at run time)
    def unplug(self) -> None:
        with self._cv:
            self.unplugged = True
            self._cv.notify_all()

