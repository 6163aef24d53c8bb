"""Frame slots in shared memory: a frame copied out of the camera outlives the recorder's death.

Why it exists: a captured frame waits in its camera's ring until the disk writer has
written it (labrig.acquire.diskwriter). That wait is milliseconds when the disk keeps
up, but a slow disk or a loaded machine lets the queue grow to hundreds of frames
(the ring grows to a share of RAM rather than drop frames), and a SIGKILL, an OOM kill
or a crash of the interpreter used to lose every one of them. So the ring's slots live
in a file on a memory file system (``/dev/shm``): the pages belong to the kernel, not
to the process, and stay when the process dies (not when the machine loses power). Each
slot has a record (pulse, counter, timestamps, and last a ``held`` flag with the trial's
token); the slot is marked held when its frame is handed to the disk writer and free
when the writer gives it back. A sidecar next to the trial's ``.partial`` file names the
spool, and ``labrig record --resume-save`` (or the next ``labrig record``) writes every
held frame that is not in the file yet (:func:`salvage`), then deletes the spool.

Where no memory file system has room, slots are ordinary memory and the recorder says
that frames queued at a kill would be lost (:func:`spool_directory` returns None).
"""
from __future__ import annotations

import json
import logging
import mmap
import os
import secrets
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from labrig.store.pids import pid_alive

logger = logging.getLogger(__name__)

PAGE = 4096
SIDECAR_SUFFIX = ".spool.json"
RECORD = np.dtype([("held", "u1"), ("token", "<u8"), ("pulse", "<i8"), ("counter", "<i8"),
                   ("cam_ts", "<f8"), ("host_t", "<f8")])
_PREFIX = "labrig-spool-"


def spool_directory(candidates: tuple[str, ...] = ("/dev/shm",)) -> Path | None:
    """A writable memory file system for frame spools, or None."""
    for c in candidates:
        d = Path(c)
        if d.is_dir() and os.access(d, os.W_OK):
            return d
    return None


def new_token() -> int:
    return secrets.randbits(63) | 1          # never 0 (a zeroed record holds nothing)


def _unlink(*paths: str) -> None:
    for p in paths:
        try:
            os.unlink(p)
        except FileNotFoundError:
            pass


class SpoolFull(Exception):
    """The memory file system has no room for one more slot (internal; the ring falls back to RAM)."""


class Spool:
    """Up to *capacity* page-aligned frame slots of one camera in files under *directory*."""

    def __init__(self, directory: Path, height: int, width: int, capacity: int, *, label: str = "cam"):
        self.frame_shape = (height, width)
        self.slot_bytes = -(-height * width // PAGE) * PAGE
        self.capacity = int(capacity)
        stem = directory / f"{_PREFIX}{os.getpid()}-{secrets.token_hex(4)}-{label}"
        self.frames_path, self.records_path = str(stem) + ".frames", str(stem) + ".records"
        self.owner_path = str(stem) + ".owner"     # the .partial whose frames it holds (written per trial)
        self._fd = os.open(self.frames_path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            os.ftruncate(self._fd, self.capacity * self.slot_bytes)
            self._frames = mmap.mmap(self._fd, self.capacity * self.slot_bytes)
            rec_bytes = max(PAGE, self.capacity * RECORD.itemsize)
            with open(self.records_path, "wb") as f:
                f.truncate(rec_bytes)
            self._rfd = os.open(self.records_path, os.O_RDWR)
            self._rmap = mmap.mmap(self._rfd, rec_bytes)
        except BaseException:
            os.close(self._fd)
            _unlink(self.frames_path, self.records_path)
            raise
        self.records = np.frombuffer(self._rmap, RECORD, count=self.capacity)
        self.used = 0
        self._finalizer = weakref.finalize(self, _unlink, self.frames_path, self.records_path, self.owner_path)

    def new_slot(self) -> tuple[int, np.ndarray]:
        """The next slot, its pages reserved now (posix_fallocate: a full memory file system is an
        error here, not a SIGBUS at the first write during the trial)."""
        if self.used >= self.capacity:
            raise SpoolFull(f"all {self.capacity} slots in use")
        i = self.used
        try:
            os.posix_fallocate(self._fd, i * self.slot_bytes, self.slot_bytes)
        except OSError as exc:
            raise SpoolFull(str(exc)) from exc
        self.used += 1
        view = np.frombuffer(self._frames, np.uint8, count=self.frame_shape[0] * self.frame_shape[1],
                             offset=i * self.slot_bytes).reshape(self.frame_shape)
        return i, view

    def hold(self, i: int, token: int, pulse: int, counter: int, cam_ts: float, host_t: float) -> None:
        r = self.records[i:i + 1]
        r["token"], r["pulse"], r["counter"], r["cam_ts"], r["host_t"] = token, pulse, counter, cam_ts, host_t
        r["held"] = 1                        # last: a half-written record holds nothing

    def free(self, i: int) -> None:
        self.records["held"][i] = 0

    def n_held(self) -> int:
        return int(self.records["held"][:self.used].sum())

    def describe(self) -> dict:
        return {"frames": self.frames_path, "records": self.records_path, "height": self.frame_shape[0],
                "width": self.frame_shape[1], "slot_bytes": self.slot_bytes, "capacity": self.capacity}

    def close(self) -> None:
        """Unmap and delete (after a trial's frames are all on disk, or when the rig closes)."""
        self.records = np.zeros(0, RECORD)
        for m in (self._frames, self._rmap):
            try:
                m.close()
            except BufferError:              # a view is still alive; the pages go with the process
                pass
        for fd in (self._fd, self._rfd):
            try:
                os.close(fd)
            except OSError:
                pass
        self._finalizer()


# ---------------------------------------------------------------------------- the sidecar and salvage
def sidecar_path(partial: str | Path) -> Path:
    return Path(str(partial) + SIDECAR_SUFFIX)


def write_sidecar(partial: str | Path, token: int, spools: list[Spool | None]) -> Path | None:
    """Name the trial's spools next to its ``.partial`` file (fsynced: it must outlive a kill)."""
    if not any(s is not None for s in spools):
        return None
    p = sidecar_path(partial)
    for s in spools:          # each spool names its trial, so a spool whose trial was deleted can be swept
        if s is not None:
            Path(s.owner_path).write_text(str(Path(partial).resolve()))
    body = json.dumps({"token": token, "cameras": [s.describe() if s is not None else None for s in spools]})
    tmp = p.with_name(p.name + ".tmp")
    with open(tmp, "w") as f:
        f.write(body)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, p)
    return p


def remove_sidecar(partial: str | Path) -> None:
    _unlink(str(sidecar_path(partial)))


@dataclass
class Held:
    pulse: int
    counter: int
    cam_ts: float
    host_t: float
    pixels: np.ndarray


def held_frames(partial: str | Path) -> list[list[Held]]:
    """Frames of the trial still held in its spools (per camera), read from the files a killed recorder left."""
    p = sidecar_path(partial)
    try:
        info = json.loads(p.read_text())
    except FileNotFoundError:
        return []
    except (OSError, ValueError) as exc:
        logger.warning("the frame spool record %s is unreadable (%s): no queued frames recovered", p, exc)
        return []
    token = int(info["token"])
    out: list[list[Held]] = []
    for cam in info["cameras"]:
        got: list[Held] = []
        if cam is not None:
            try:
                rec = np.fromfile(cam["records"], RECORD)
                data = np.memmap(cam["frames"], np.uint8, "r")
            except (OSError, ValueError) as exc:
                logger.warning("frame spool %s is gone (%s): its queued frames cannot be recovered",
                               cam["frames"], exc)
                out.append(got)
                continue
            h, w, sb = int(cam["height"]), int(cam["width"]), int(cam["slot_bytes"])
            for i in np.flatnonzero((rec["held"] == 1) & (rec["token"] == token)):
                if (i + 1) * sb > data.size:
                    continue
                px = np.array(data[i * sb:i * sb + h * w]).reshape(h, w)
                r = rec[i]
                got.append(Held(int(r["pulse"]), int(r["counter"]), float(r["cam_ts"]), float(r["host_t"]), px))
            del data
        out.append(got)
    return out


def discard(partial: str | Path) -> None:
    """Delete a trial's spool files and its sidecar (after salvage)."""
    p = sidecar_path(partial)
    try:
        info = json.loads(p.read_text())
        for cam in info.get("cameras", []):
            if cam is not None:
                _unlink(cam["frames"], cam["records"], _owner_of(cam["records"]))
    except (OSError, ValueError):
        pass
    _unlink(str(p))


def _owner_of(records_path: str) -> str:
    return records_path[:-len(".records")] + ".owner"


def sweep(directory: Path | None) -> int:
    """Delete spools left by recorders that died holding no frame, or whose trial file is gone (deleted
    without being resumed: nothing left to recover into); returns how many."""
    if directory is None or not directory.is_dir():
        return 0
    n = 0
    for rec in directory.glob(_PREFIX + "*.records"):
        try:
            pid = int(rec.name[len(_PREFIX):].split("-")[0])
        except ValueError:
            continue
        if pid_alive(pid):
            continue
        try:
            held = int((np.fromfile(rec, RECORD)["held"] == 1).sum())
        except (OSError, ValueError):
            held = 0
        owner = Path(_owner_of(str(rec)))
        try:
            trial = Path(owner.read_text().strip())
            gone = not trial.exists()
        except OSError:
            gone = False             # no owner recorded: keep what it holds
        if held == 0 or gone:
            _unlink(str(rec), str(rec)[:-len(".records")] + ".frames", str(owner))
            n += 1
    return n

