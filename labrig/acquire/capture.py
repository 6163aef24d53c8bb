"""One camera's capture thread and the state the trial's threads share (labrig.acquire.recorder runs them).

The first fault ends the trial (:meth:`TrialState.fault`). An end that was asked
for (cancel, Ctrl-C, a signal) drains: the cameras still deliver the frames of
the pulses already sent, which are captured and queued in the driver; a device
fault ends the capture threads at once.
"""
from __future__ import annotations

import dataclasses
import logging
import threading
import time

from labrig.acquire import boxcheck
from labrig.acquire.camera import Camera
from labrig.acquire.mapping import MappingEvent, PulseMapper
from labrig.errors import DeviceDisconnectedError, DeviceError, DeviceTimeoutError

logger = logging.getLogger(__name__)


@dataclasses.dataclass
class Progress:
    phase: str      # "capture" or "save"
    done: int
    total: int
    message: str = ""
    received: tuple[int, ...] = ()   # capture: frames received so far, per camera
    missing: tuple[int, ...] = ()    # capture: pulses passed without a frame so far, per camera


class TrialState:
    """Shared by the capture threads and the main thread: the first fault ends the trial."""

    def __init__(self):
        self.stop = threading.Event()          # the trial has ended (first fault, cancel, signal)
        self.quit = threading.Event()          # capture threads leave now (a device fault, or the drain is over)
        self.lock = threading.Lock()
        self.reason = ""
        self.camera_errors: dict[int, str] = {}
        self.warnings: list[str] = []
        self.after_last: list[str] = []     # frames after pulse N-1 (expected when the box sent extra pulses)
        self.pulses_started: float | None = None
        self.halted_at: float | None = None    # the box stopped early (cancel, fault): no later pulses
        self.pulses_requested = threading.Event()
        self.deadline = float("inf")

    def warn(self, text: str) -> None:
        with self.lock:
            self.warnings.append(text)

    def fault(self, reason: str, cam: int | None = None, drain: bool = False) -> None:
        """End the trial. ``drain``: an end asked for (cancel, Ctrl-C, a signal) with the devices fine: the
        cameras still deliver the frames of the pulses already sent (captured, queued in the driver)."""
        with self.lock:
            if cam is not None:
                self.camera_errors.setdefault(cam, reason)
            if not self.reason:
                self.reason = reason
        logger.warning("trial fault%s: %s", "" if cam is None else f" (camera {cam + 1})", reason)
        if not drain:
            self.quit.set()
        self.stop.set()


def capture_camera(ci: int, cam: Camera, buf, mapper: PulseMapper, state: TrialState, saver, stall: float,
                   disk, box, preview=None) -> None:
    """The capture thread of camera *ci*: frames into ring slots, mapped to pulses, handed to the disk writer."""
    n = buf.shape[0]
    last_frame = None
    slot = None
    try:
        while not state.quit.is_set():
            if mapper.expected_next() >= n:
                return
            if slot is None:
                slot = buf.ring.take(state.quit)
            try:
                _, meta = cam.get_frame(out=slot, timeout_s=min(0.1, stall))
            except DeviceTimeoutError:
                if state.stop.is_set():
                    return          # the trial was ended and the camera has nothing more queued
                now = time.monotonic()
                if state.pulses_started is None:
                    continue
                if now > state.deadline:
                    return          # trial over: whatever did not come is missing
                if now - (last_frame or state.pulses_started) > stall:
                    reason = boxcheck.diagnose_stall(box, cam.name, mapper.last_index, stall, n)
                    if reason is None:
                        return      # the box sent all n pulses: what did not come is a missing row
                    state.fault(reason, ci)
                    return
                continue
            except DeviceDisconnectedError as exc:
                state.fault(f"camera {cam.name} disconnected after pulse {mapper.last_index}: {exc}", ci)
                return
            except DeviceError as exc:
                state.fault(f"camera {cam.name} failed after pulse {mapper.last_index}: {exc}", ci)
                return
            last_frame = time.monotonic()
            if not state.pulses_requested.is_set():
                # The box was reset and checked stopped before arming: this frame has no pulse.
                mapper.events.append(MappingEvent("stray_frame", -1, f"frame (counter {meta.counter}) "
                                                  "before the trial's pulses were requested: discarded"))
                mapper.first_counter = meta.counter + 1
                continue
            k = mapper.add(meta.counter, meta.cam_timestamp)
            if k is None:
                continue
            buf.store(k, meta.counter, meta.cam_timestamp, meta.host_time)
            saver.last_index[ci] = k
            if preview is not None:
                preview.offer(ci, slot, meta, k)
            disk.put(ci, k, slot)           # the disk writer owns the slot now
            slot = None
            if k == n - 1:
                _probe_extra(cam, mapper, state, buf.scratch)
                return
    except Exception as exc:     # a bug must end the trial visibly, not hang it
        state.fault(f"capture thread of camera {cam.name} crashed: {exc!r}", ci)
    finally:
        if slot is not None:
            buf.ring.give(slot)
        saver.finished[ci].set()

def _probe_extra(cam: Camera, mapper: PulseMapper, state: TrialState, scratch) -> None:
    """After the last pulse, no frame may follow: one that does means a stray trigger shifted frames."""
    try:
        _, meta = cam.get_frame(out=scratch, timeout_s=3.0 / mapper.rate_hz)
    except DeviceError:
        return                       # timeout (the normal case) or the camera went away afterwards
    mapper.add(meta.counter, meta.cam_timestamp)     # records an extra_frame (or stray_frame) event
    state.after_last.append(f"camera {cam.name} delivered a frame after the trial's last pulse (counter "
                            f"{meta.counter}): a stray trigger may have shifted its frames; check its events")
