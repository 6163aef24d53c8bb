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

import logging
import os
import threading
from pathlib import Path

import numpy as np

from labrig.acquire.spool import Spool, SpoolFull, new_token, spool_directory, sweep
from labrig.store.diskio import aligned_empty
from labrig.errors import RecordingError

logger = logging.getLogger(__name__)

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
    """Free frame slots of one camera. ``take`` never waits on the disk while the budget lasts.

    With a *spool* (labrig.acquire.spool) the slots are in shared memory and a slot handed to the
    disk writer is marked held there (:meth:`hold`), so its frame outlives a killed recorder."""

    def __init__(self, height: int, width: int, n_slots: int, spool: Spool | None = None):
        self.frame_shape = (height, width)
        self.spool = spool
        self.token = 0                   # the trial's token in held slot records (set per trial)
        self.unspooled = 0               # slots in ordinary memory because the spool had no room
        self._index: dict[int, int] = {}   # id(slot) -> spool slot number
        self._free = [self._new() for _ in range(n_slots)]
        self._cond = threading.Condition()
        self.size = n_slots
        self.budget = n_slots            # slots this trial may hold at most (set per trial)
        self.grown = 0                   # slots added this trial because the disk fell behind
        self.waits = 0                   # times a capture thread had to wait for a slot

    def _new(self) -> np.ndarray:
        if self.spool is not None:
            try:
                i, s = self.spool.new_slot()
            except SpoolFull as exc:
                self.unspooled += 1
                if self.unspooled == 1:
                    logger.warning("frame spool full (%s): further ring slots are in process memory, and "
                                   "frames queued in them are lost if the recorder is killed", exc)
            else:
                s.reshape(-1)[::PAGE] = 0      # first touch now, not during the trial
                self._index[id(s)] = i
                return s
        return _slot(*self.frame_shape)

    def take(self, stop: threading.Event | None = None) -> np.ndarray:
        with self._cond:
            while True:
                if self._free:
                    return self._free.pop()
                if self.size < self.budget:
                    self.size += 1
                    self.grown += 1
                    return self._new()
                self.waits += 1
                self._cond.wait(0.05)
                if stop is not None and stop.is_set() and not self._free:
                    return self._new()   # the trial is ending: do not block its last frames

    def reserve(self, n_slots: int) -> None:
        """Hold at least *n_slots* touched slots (before a trial)."""
        with self._cond:
            while self.size < n_slots:
                self._free.append(self._new())
                self.size += 1

    def hold(self, slot: np.ndarray, pulse: int, counter: int, cam_ts: float, host_t: float) -> None:
        """The slot's frame (pulse *pulse*) is on its way to disk: record it in the spool."""
        i = self._index.get(id(slot))
        if i is not None and self.spool is not None:
            self.spool.hold(i, self.token, pulse, counter, cam_ts, host_t)

    def give(self, slot: np.ndarray) -> None:
        i = self._index.get(id(slot))
        if i is not None and self.spool is not None:
            self.spool.free(i)
        with self._cond:
            self._free.append(slot)
            self._cond.notify()


class CameraBuffer:
    """Per-pulse records of one camera for one trial, plus its frame ring."""

    def __init__(self, n_frames: int, height: int, width: int, ring_slots: int = 16, spool: Spool | None = None):
        if n_frames <= 0 or height <= 0 or width <= 0:
            raise ValueError(f"buffer needs positive sizes, got {n_frames} x {height} x {width}")
        self.shape = (n_frames, height, width)
        self.ring = FrameRing(height, width, ring_slots, spool)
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

    def reset(self, budget_slots: int, token: int = 0) -> None:
        self.ring.token = token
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
    """Keeps camera rings between trials (allocating and touching slots is slow here).

    *spool_dir*: where the rings' slots live in shared memory ("auto": /dev/shm when writable;
    None: process memory, and frames queued at a kill are lost). See labrig.acquire.spool."""

    def __init__(self, ring_seconds: float = 0.25, min_slots: int = 8, memory_share: float = 0.5,
                 spool_dir: str | Path | None = "auto"):
        self.ring_seconds, self.min_slots, self.memory_share = ring_seconds, min_slots, memory_share
        self.spool_dir = spool_directory() if spool_dir == "auto" else (Path(spool_dir) if spool_dir else None)
        if self.spool_dir is None and spool_dir == "auto":
            logger.warning("no writable /dev/shm: frame rings are in process memory, and frames queued for "
                           "the disk are lost if the recorder is killed")
        self.token = 0                   # the current trial's token in the spools' held records
        self._swept = False
        self._buffers: dict[int, CameraBuffer] = {}

    def _spool(self, i: int, n_frames: int, height: int, width: int) -> Spool | None:
        if self.spool_dir is None:
            return None
        if not self._swept:
            self._swept = True
            n = sweep(self.spool_dir)
            if n:
                logger.info("deleted %d frame spools left by recorders that died holding no frame", n)
        try:
            return Spool(self.spool_dir, height, width, n_frames + self.min_slots, label=f"cam{i + 1}")
        except OSError as exc:
            logger.warning("no frame spool in %s (%s): frames queued for the disk are lost if the recorder "
                           "is killed", self.spool_dir, exc)
            return None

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
        for i, b in self._buffers.items():
            if kept.get(i) is not b:
                _close(b)
        self._buffers = {i: kept.get(i) or CameraBuffer(*s, ring_slots=n, spool=self._spool(i, *s))
                         for i, (s, n) in enumerate(zip(shapes, n_slots))}
        for b, n in zip(self._buffers.values(), n_slots):
            b.ring.reserve(n)
        out = [self._buffers[i] for i in range(len(shapes))]
        share = (avail if avail is not None else 1 << 30) * self.memory_share / max(1, len(out))
        self.token = new_token()
        for b in out:     # a ring may grow to its share of free RAM (or the whole trial) if the disk lags
            b.reset(min(b.shape[0], int(share // b.frame_bytes)), self.token)
        return out

    def spools(self) -> list[Spool | None]:
        return [self._buffers[i].ring.spool for i in sorted(self._buffers)]

    def release(self) -> None:
        for b in self._buffers.values():
            _close(b)
        self._buffers.clear()


def _close(b: CameraBuffer) -> None:
    if b.ring.spool is not None:
        b.ring.spool.close()
        b.ring.spool = None
