"""Preallocated, pre-touched RAM buffers for one trial (no allocation per frame).

Why it exists: a 4-camera 1000-frame trial is 5.7 GB of raw frames arriving at
1.43 GB/s, more than the page cache writes back; the robust design keeps the
whole trial in RAM and writes it during and after the trial. On this kind of
VM, memory is slow on first touch (~0.45 GB/s), so buffers are touched page by
page before the trial and kept for the next trial of the same shape.
Rows are indexed by pulse number, like the trial file: row k holds pulse k.
"""
from __future__ import annotations

import os

import numpy as np

from labrig.errors import RecordingError

PAGE = 4096


def available_memory() -> int | None:
    """Bytes of RAM available to a new allocation (MemAvailable), or None when unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return None


class CameraBuffer:
    """Frames and per-frame metadata of one camera for one trial."""

    def __init__(self, n_frames: int, height: int, width: int):
        if n_frames <= 0 or height <= 0 or width <= 0:
            raise ValueError(f"buffer needs positive sizes, got {n_frames} x {height} x {width}")
        self.shape = (n_frames, height, width)
        self.raw = np.empty(self.shape, np.uint8)
        self.raw.reshape(-1)[::PAGE] = 0          # first touch now, not during the trial
        self.scratch = np.zeros((height, width), np.uint8)   # for frames that belong to no row
        self.received = np.zeros(n_frames, bool)
        self.counter = np.full(n_frames, -1, np.int64)
        self.cam_ts = np.full(n_frames, np.nan)
        self.host_t = np.full(n_frames, np.nan)
        self.n_received = 0

    @property
    def nbytes(self) -> int:
        return self.raw.nbytes

    def reset(self) -> None:
        self.received[:] = False
        self.counter[:] = -1
        self.cam_ts[:] = np.nan
        self.host_t[:] = np.nan
        self.n_received = 0

    def store(self, k: int, counter: int, cam_ts: float, host_t: float) -> None:
        """Record that row k now holds a frame (pixels must already be in raw[k])."""
        self.counter[k], self.cam_ts[k], self.host_t[k] = counter, cam_ts, host_t
        self.received[k] = True      # last: the saver reads a row only once this is set
        self.n_received += 1

    def missing(self) -> np.ndarray:
        return np.flatnonzero(~self.received)


class BufferPool:
    """Keeps camera buffers between trials (allocating and touching 5.7 GB takes ~13 s)."""

    def __init__(self, headroom: float = 1.10):
        self.headroom = headroom
        self._buffers: dict[int, CameraBuffer] = {}

    def get(self, shapes: list[tuple[int, int, int]]) -> list[CameraBuffer]:
        kept = {i: b for i, b in self._buffers.items() if i < len(shapes) and b.shape == shapes[i]}
        need = sum(int(np.prod(s)) for i, s in enumerate(shapes) if i not in kept)
        avail = available_memory()
        if need and avail is not None and need * self.headroom > avail:
            raise RecordingError(f"not enough RAM for the trial buffers: need {need / 1e9:.2f} GB, "
                                 f"{avail / 1e9:.2f} GB available (record fewer frames or a smaller ROI)")
        self._buffers = {i: kept.get(i) or CameraBuffer(*s) for i, s in enumerate(shapes)}
        out = [self._buffers[i] for i in range(len(shapes))]
        for b in out:
            b.reset()
        return out

    def release(self) -> None:
        self._buffers.clear()
