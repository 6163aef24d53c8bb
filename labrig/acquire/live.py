"""The open rig between trials: idle live view, one-frame grabs, and a preview that keeps to a CPU budget.

Why it exists: a user at the rig wants to see the cameras before and during a
trial, but only the recorder may take capture time. Between trials the
cameras are software-triggered at display rate and each frame is offered to
:class:`labrig.acquire.preview.Preview` (the slot the recorder fills during
a trial). :class:`PreviewThrottle` measures what showing a preview costs (the
caller times its conversion and drawing) and stretches the interval so the
preview stays under its share of a core; during a recording the share is
smaller still.
"""
from __future__ import annotations

import logging
import threading
import time
from typing import Callable

from labrig.acquire.preview import Preview
from labrig.errors import LabrigError

logger = logging.getLogger(__name__)

IDLE_SHARE = 0.10
"""Share of one core the preview may use between trials."""

RECORDING_SHARE = 0.03
"""Share of one core the preview may use while a trial is recorded."""


class PreviewThrottle:
    """When the next preview may be drawn so that drawing takes at most ``share`` of one core.

    ``due(now)`` says whether to draw; ``spent(seconds)`` after drawing
    records its cost (CPU seconds of the drawing thread), which sets the next
    interval to ``max(min_interval, cost / share)``.
    """

    def __init__(self, share: float = IDLE_SHARE, min_interval: float = 0.5,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.share, self.min_interval, self.clock = float(share), float(min_interval), clock
        self.next_at = 0.0
        self.interval = self.min_interval
        self.cost_s = 0.0          # running mean of one update's cost
        self.total_s = 0.0
        self.updates = 0
        self.started = clock()

    def due(self, now: float | None = None) -> bool:
        return (self.clock() if now is None else now) >= self.next_at

    def spent(self, seconds: float, now: float | None = None) -> None:
        now = self.clock() if now is None else now
        self.updates += 1
        self.total_s += seconds
        # a dearer drawing counts at once, a cheaper one slowly: the budget errs on the capture's side
        self.cost_s = seconds if seconds >= self.cost_s else 0.7 * self.cost_s + 0.3 * seconds
        self.interval = max(self.min_interval, self.cost_s / max(self.share, 1e-6))
        self.next_at = now + self.interval

    def set_share(self, share: float) -> None:
        self.share = float(share)
        self.interval = max(self.min_interval, self.cost_s / max(self.share, 1e-6))

    @property
    def cpu_share(self) -> float:
        """Measured CPU share of the preview since it started."""
        wall = self.clock() - self.started
        return self.total_s / wall if wall > 0 else 0.0


class LiveRig:
    """An open rig (``rig.box``, ``rig.cameras``, ``rig.sim``) plus its preview and idle live view."""

    def __init__(self, rig, preview_hz: float = 2.0) -> None:
        self.rig = rig
        self.box = rig.box
        self.cameras = list(rig.cameras)
        self.sim = getattr(rig, "sim", None)
        self.preview = Preview(len(self.cameras), [c.bayer for c in self.cameras], max_hz=preview_hz)
        self.preview_hz = float(preview_hz)
        self.throttle = PreviewThrottle(IDLE_SHARE)
        self._stop = threading.Event()
        self._idle = threading.Event()
        self._idle.set()
        self.recording = threading.Event()     # set by the record use case while a trial runs
        self.live_error: LabrigError | None = None

    @property
    def live(self) -> bool:
        return not self._idle.is_set()

    def run_live(self) -> None:
        """Blocking loop (run it in a worker): software-trigger every camera at ``preview_hz``."""
        self._stop.clear()
        self._idle.clear()
        cams = [c for c in self.cameras if c.capabilities.software_trigger]
        try:
            for c in cams:
                c.set_trigger("software")
                c.arm()
            while not self._stop.wait(max(1.0 / self.preview_hz, self.throttle.interval)):
                for i, c in enumerate(self.cameras):
                    if c in cams:
                        c.trigger_software()
                        raw, meta = c.get_frame(timeout_s=1.0)
                        self.preview.offer(i, raw, meta, -1)
        except LabrigError as exc:
            self.live_error = exc
            raise
        finally:
            for c in cams:
                if c.state == "armed":
                    c.stop()
                if c.state == "open":
                    c.set_trigger("hardware")
            self._idle.set()

    def grab(self, timeout_s: float = 2.0) -> list:
        """One software-triggered raw frame per camera (e.g. of the calibration object); blocking."""
        self.pause_live()
        frames = []
        for c in self.cameras:
            c.set_trigger("software")
            c.arm()
            try:
                c.trigger_software()
                raw, _meta = c.get_frame(timeout_s=timeout_s)
                frames.append(raw.copy())
            finally:
                c.stop()
                c.set_trigger("hardware")
        return frames

    def pause_live(self, timeout: float = 5.0) -> None:
        """Stop the idle live view and wait until the cameras are disarmed."""
        self._stop.set()
        self._idle.wait(timeout)

    def close(self) -> None:
        self.pause_live()
        self.rig.close()
