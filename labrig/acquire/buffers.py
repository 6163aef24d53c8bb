"""Per-camera trial records and a small ring of pre-touched, page-aligned frame slots.

Why it exists: frames go to the trial file while they are captured (see
labrig.acquire.diskwriter), so RAM holds only the frames on their way to the
disk, not the whole trial (5.7 GB for 4 x 1000 frames at 2048x700). A camera
copies each frame into a free slot of its ring; the disk writer writes it
with O_DIRECT (hence page-aligned slots) and gives the slot back. When the
disk falls behind, the ring grows instead of making the capture wait, up to a
memory budget; only past it does a capture thread wait for a slot. Memory on
this kind of VM is slow on first touch (~0.45 GB/s), so slots are touched
before the trial and kept for the next trial of the same shape.
Rows of the records are indexed by pulse number, like the trial file.
"""
from __future__ import annotations

import os
import threading

import numpy as np

from labrig.store.diskio import aligned_empty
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


def _slot(height: int, width: int) -> np.ndarray:
    s = aligned_empty((height, width))
    s.reshape(-1)[::PAGE] = 0          # first touch now, not during the trial
    return s


class FrameRing:
    """Free frame slots of one camera. ``take`` never waits on the disk while the budget lasts."""

    def __init__(self, height: int, width: int, n_slots: int):
        self.frame_shape = (height, width)
        self._free = [_slot(height, width) for _ in range(n_slots)]
        self._cond = threading.Condition()
        self.size = n_slots
        self.budget = n_slots            # slots this trial may hold at most (set per trial)
        self.grown = 0                   # slots added this trial because the disk fell behind
        self.waits = 0                   # times a capture thread had to wait for a slot

    def take(self, stop: threading.Event | None = None) -> np.ndarray:
        with self._cond:
            while True:
                if self._free:
                    return self._free.pop()
                if self.size < self.budget:
                    self.size += 1
                    self.grown += 1
                    return _slot(*self.frame_shape)
                self.waits += 1
                self._cond.wait(0.05)
                if stop is not None and stop.is_set() and not self._free:
                    return _slot(*self.frame_shape)   # the trial is ending: do not block its last frames

    def reserve(self, n_slots: int) -> None:
        """Hold at least *n_slots* touched slots (before a trial)."""
        with self._cond:
            while self.size < n_slots:
                self._free.append(_slot(*self.frame_shape))
                self.size += 1

    def give(self, slot: np.ndarray) -> None:
        with self._cond:
            self._free.append(slot)
            self._cond.notify()


class CameraBuffer:
    """Per-pulse records of one camera for one trial, plus its frame ring."""

    def __init__(self, n_frames: int, height: int, width: int, ring_slots: int = 16):
        if n_frames <= 0 or height <= 0 or width <= 0:
            raise ValueError(f"buffer needs positive sizes, got {n_frames} x {height} x {width}")
        self.shape = (n_frames, height, width)
        self.ring = FrameRing(height, width, ring_slots)
        self.scratch = np.zeros((height, width), np.uint8)   # for frames that belong to no row
        self.received = np.zeros(n_frames, bool)     # captured into RAM
        self.written = np.zeros(n_frames, bool)      # pixels and record on disk
        self.counter = np.full(n_frames, -1, np.int64)
        self.cam_ts = np.full(n_frames, np.nan)
        self.host_t = np.full(n_frames, np.nan)
        self.n_received = 0
        self.n_written = 0

    @property
    def frame_bytes(self) -> int:
        return self.shape[1] * self.shape[2]

    def reset(self, budget_slots: int) -> None:
        self.received[:] = False
        self.written[:] = False
        self.counter[:] = -1
        self.cam_ts[:] = np.nan
        self.host_t[:] = np.nan
        self.n_received = self.n_written = 0
        self.ring.budget = max(self.ring.size, budget_slots)
        self.ring.grown = self.ring.waits = 0

    def store(self, k: int, counter: int, cam_ts: float, host_t: float) -> None:
        """Record that pulse k's frame was captured (its pixels are in a ring slot on the way to disk)."""
        self.counter[k], self.cam_ts[k], self.host_t[k] = counter, cam_ts, host_t
        self.received[k] = True
        self.n_received += 1

    def missing(self) -> np.ndarray:
        """Pulses with no frame on disk."""
        return np.flatnonzero(~self.written)


class BufferPool:
    """Keeps camera rings between trials (allocating and touching slots is slow here)."""

    def __init__(self, ring_seconds: float = 0.25, min_slots: int = 8, memory_share: float = 0.5):
        self.ring_seconds, self.min_slots, self.memory_share = ring_seconds, min_slots, memory_share
        self._buffers: dict[int, CameraBuffer] = {}

    def get(self, shapes: list[tuple[int, int, int]], rate_hz: float = 250.0,
            backlog_frames: int = 0) -> list[CameraBuffer]:
        """Rings for a trial; *backlog_frames*: frames per camera expected to wait for a slow disk,
        allocated and touched now (growing a ring during the trial costs first-touch time that the
        capture threads do not have)."""
        n_slots = [min(s[0], max(self.min_slots, int(self.ring_seconds * rate_hz), backlog_frames))
                   for s in shapes]
        kept = {i: b for i, b in self._buffers.items() if i < len(shapes) and b.shape == shapes[i]}
        need = sum(n * s[1] * s[2] for i, (n, s) in enumerate(zip(n_slots, shapes)) if i not in kept)
        avail = available_memory()
        if need and avail is not None and need * 1.10 > avail:
            raise RecordingError(f"not enough RAM for the frame rings: need {need / 1e9:.2f} GB, "
                                 f"{avail / 1e9:.2f} GB available")
        self._buffers = {i: kept.get(i) or CameraBuffer(*s, ring_slots=n) for i, (s, n)
                         in enumerate(zip(shapes, n_slots))}
        for b, n in zip(self._buffers.values(), n_slots):
            b.ring.reserve(n)
        out = [self._buffers[i] for i in range(len(shapes))]
        share = (avail if avail is not None else 1 << 30) * self.memory_share / max(1, len(out))
        for b in out:     # a ring may grow to its share of free RAM (or the whole trial) if the disk lags
            b.reset(min(b.shape[0], int(share // b.frame_bytes)))
        return out

    def release(self) -> None:
        self._buffers.clear()
