"""Disk primitives for trial files: page-aligned buffers, O_DIRECT writes, a write-speed probe.

Why it exists: a rig writes 1.43 GB/s of raw frames (4 x 2048x700 at 250 Hz)
and the page cache here writes back at only ~0.35 GB/s, so frames go to disk
with O_DIRECT (no page cache) into a preallocated, aligned region of the trial
file. O_DIRECT needs the buffer, the file offset and the length all aligned to
the block size (4096 here); :func:`aligned_empty` makes such buffers and
:class:`DirectFile` falls back to buffered ``pwrite`` where one of them is not
aligned or the filesystem refuses O_DIRECT. ``measure_write_speed`` is the one
probe the recorder (before arming) and ``labrig doctor`` use.
"""
from __future__ import annotations

import errno
import fcntl
import logging
import os
import time
import uuid
from pathlib import Path

import numpy as np

from labrig.errors import DiskSpaceError, TrialFileError

logger = logging.getLogger(__name__)

ALIGN = 4096


def aligned_empty(shape, dtype=np.uint8, align: int = ALIGN) -> np.ndarray:
    """An uninitialised array whose data starts on an *align*-byte boundary."""
    dtype = np.dtype(dtype)
    n = int(np.prod(shape)) * dtype.itemsize
    raw = np.empty(n + align, np.uint8)
    start = (-raw.ctypes.data) % align
    return raw[start:start + n].view(dtype).reshape(shape)


def is_aligned(arr: np.ndarray, offset: int, align: int = ALIGN) -> bool:
    return (arr.ctypes.data % align == 0 and offset % align == 0 and arr.nbytes % align == 0
            and arr.flags.c_contiguous)


class DirectFile:
    """Two descriptors on one file: O_DIRECT for aligned frame blocks, buffered for the rest."""

    def __init__(self, path: str | Path, direct: bool = True):
        self.path = Path(path)
        self.fd = os.open(self.path, os.O_RDWR)
        self.dfd = None
        if direct and hasattr(os, "O_DIRECT"):
            try:
                self.dfd = os.open(self.path, os.O_RDWR | os.O_DIRECT)
            except OSError as exc:      # e.g. a filesystem without O_DIRECT: buffered writes instead
                logger.info("O_DIRECT not available on %s (%s); using buffered writes", self.path, exc)

    def pwrite(self, data: np.ndarray | bytes, offset: int) -> int:
        if isinstance(data, np.ndarray):
            arr = data if data.flags.c_contiguous else np.ascontiguousarray(data)
            use = self.dfd if self.dfd is not None and is_aligned(arr, offset) else self.fd
            buf = memoryview(arr).cast("B")
        else:
            use, buf = self.fd, memoryview(data)
        try:
            n = os.pwrite(use, buf, offset)
        except OSError as exc:
            if exc.errno == errno.EINVAL and use == self.dfd:   # O_DIRECT refused this write: buffered
                n = os.pwrite(self.fd, buf, offset)
            elif exc.errno in (errno.ENOSPC, errno.EDQUOT):
                raise DiskSpaceError(f"disk full while writing {self.path}") from exc
            else:
                raise TrialFileError(f"write to {self.path} failed: {exc}") from exc
        if n != len(buf):
            raise DiskSpaceError(f"short write to {self.path} ({n} of {len(buf)} bytes; disk full?)")
        return n

    def pread_into(self, out: np.ndarray, offset: int) -> None:
        use = self.dfd if self.dfd is not None and is_aligned(out, offset) else self.fd
        buf = memoryview(out).cast("B")
        try:
            n = os.preadv(use, [buf], offset)
        except OSError as exc:
            raise TrialFileError(f"read from {self.path} failed: {exc}") from exc
        if n != len(buf):
            raise TrialFileError(f"{self.path} is truncated: read {n} of {len(buf)} bytes at {offset}")

    def reserve(self, size: int) -> None:
        """Allocate the file's blocks up to *size* now, so later writes cannot meet a full disk."""
        try:
            os.posix_fallocate(self.fd, 0, size)
        except OSError as exc:
            if exc.errno in (errno.ENOSPC, errno.EDQUOT):
                raise DiskSpaceError(f"not enough free disk space for {self.path}: it needs "
                                     f"{size / 1e9:.2f} GB") from exc
            if exc.errno not in (errno.EOPNOTSUPP, errno.EINVAL, errno.ENOSYS):
                raise TrialFileError(f"cannot reserve disk space for {self.path}: {exc}") from exc
            logger.info("fallocate not supported on %s: disk space not reserved", self.path)

    def lock(self) -> None:
        """Mark the file as being written by this process (a POSIX record lock, released when the
        process dies, so a killed recorder's file can be resumed and a live one cannot)."""
        try:
            fcntl.lockf(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            raise TrialFileError(f"{self.path} is being written by another labrig process") from exc

    def sync(self) -> None:
        os.fsync(self.fd)

    def close(self) -> None:
        for fd in (self.dfd, self.fd):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.fd, self.dfd = -1, None


def measure_write_speed(directory: str | Path, nbytes: int = 256 << 20, block: int = 4 << 20) -> float:
    """Sustained write speed (bytes/s) of the disk holding *directory*, the way trials write
    (O_DIRECT, aligned blocks, then fsync). Writes a temporary file there and deletes it."""
    d = Path(directory)
    while not d.exists():
        d = d.parent
    path = d / f".labrig-speed-{uuid.uuid4().hex[:8]}.tmp"
    buf = aligned_empty(block)
    buf[:] = np.random.default_rng(0).integers(0, 256, block, dtype=np.uint8)
    nblocks = max(1, nbytes // block)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as exc:
        raise TrialFileError(f"cannot write in {d}: {exc}") from exc
    f = None
    try:
        os.close(fd)
        f = DirectFile(path)
        t0 = time.perf_counter()
        for i in range(nblocks):
            f.pwrite(buf, i * block)
        f.sync()
        dt = time.perf_counter() - t0
    finally:
        if f is not None:
            f.close()
        path.unlink(missing_ok=True)
    return nblocks * block / dt if dt > 0 else float("inf")
