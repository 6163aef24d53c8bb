"""Decimated live preview per camera for the terminal UI: latest frame only, never waited on.

Why it exists: only the recorder may see every frame (preview at display
rate, record at camera rate). ``offer`` is called from the capture threads
for every frame; it returns at once unless this camera's preview is due
(at most ``max_hz``), and then copies the raw frame into the camera's single
slot, replacing the older one. If the UI is reading that slot at that moment,
the frame is skipped rather than waited for. The reader pays for colour
conversion and down-scaling (``latest_rgb``).
"""
from __future__ import annotations

import threading
import time
from typing import Callable

import numpy as np

from labrig.bayer import half_size_rgb


class Preview:
    def __init__(self, n_cameras: int, bayers: list[str | None], max_hz: float = 10.0,
                 clock: Callable[[], float] = time.monotonic):
        if max_hz <= 0:
            raise ValueError(f"preview rate must be positive, got {max_hz}")
        if len(bayers) != n_cameras:
            raise ValueError(f"{len(bayers)} Bayer patterns for {n_cameras} cameras")
        self.period, self.clock, self.bayers = 1.0 / max_hz, clock, list(bayers)
        self._locks = [threading.Lock() for _ in range(n_cameras)]
        self._frames: list[np.ndarray | None] = [None] * n_cameras
        self._info: list[tuple[int, object] | None] = [None] * n_cameras
        self._due = [0.0] * n_cameras
        self.offered = [0] * n_cameras
        self.taken = [0] * n_cameras
        self.version = [0] * n_cameras

    def offer(self, cam: int, raw: np.ndarray, meta=None, pulse: int = -1) -> bool:
        """Maybe keep this frame as camera *cam*'s preview; never blocks. True when kept."""
        self.offered[cam] += 1
        now = self.clock()
        if now < self._due[cam]:
            return False
        lock = self._locks[cam]
        if not lock.acquire(blocking=False):
            return False
        try:
            slot = self._frames[cam]
            if slot is None or slot.shape != raw.shape:
                slot = self._frames[cam] = np.empty_like(raw)
            np.copyto(slot, raw)
            self._info[cam] = (pulse, meta)
            self._due[cam] = now + self.period
            self.taken[cam] += 1
            self.version[cam] += 1
            return True
        finally:
            lock.release()

    def latest_raw(self, cam: int) -> tuple[np.ndarray, int, object] | None:
        """(copy of the raw frame, pulse, FrameMeta) of the newest preview, or None."""
        with self._locks[cam]:
            if self._frames[cam] is None:
                return None
            pulse, meta = self._info[cam]
            return self._frames[cam].copy(), pulse, meta

    def latest_rgb(self, cam: int, max_width: int = 256) -> tuple[np.ndarray, int] | None:
        """A small RGB image (width <= max_width) of the newest preview and its pulse, or None."""
        got = self.latest_raw(cam)
        if got is None:
            return None
        raw, pulse, _ = got
        bayer = self.bayers[cam]
        img = half_size_rgb(raw, bayer) if bayer else np.repeat(raw[::2, ::2, None], 3, axis=2)
        step = max(1, int(np.ceil(img.shape[1] / max_width)))
        return np.ascontiguousarray(img[::step, ::step]), pulse
