"""Claims: which worker is tracking which trial, safe on a network filesystem.

A claim is a small JSON file ``DATA/.labrig/claims/<key>.claim`` created with
``O_CREAT | O_EXCL`` (atomic on local disks and on NFS v3/v4: exactly one
creator wins). Its owner rewrites it every few seconds (a heartbeat: a counter
``beat`` that grows, written to a temporary file and renamed over the claim).
``flock`` is not used: NFS locks are advisory, vanish with a client's lease and
are not honoured by every server.

A claim is *stale* - its owner is gone - when

* its owner ran on this host and that process no longer exists (this host's
  boot id matches; a worker restarted after a crash takes its trials back at
  once), or
* its content has not changed for ``lease`` seconds of the *observer's own*
  clock (no comparison of two machines' clocks, so clock skew between the
  analysis server and the rigs does not matter).

Breaking a stale claim takes a second exclusive file ``<key>.break`` so two
workers never break and re-create one claim at the same moment; the breaker
re-reads the claim under it and removes it only if it is still the stale one.
Before a run is written, the task checks that the claim still carries its
token (``holds``), so a worker that was presumed dead (frozen longer than the
lease) and wakes up does not store a second run.
"""
from __future__ import annotations

import dataclasses
import json
import logging
import os
import socket
import time
import uuid
from pathlib import Path

from labrig.store.pids import pid_alive

logger = logging.getLogger(__name__)

CLAIM_SUFFIX = ".claim"
BREAK_SUFFIX = ".break"
FILE_MODE = 0o664


def boot_id() -> str:
    """This machine's boot id (a pid means nothing after a reboot); '' where there is none."""
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return ""


@dataclasses.dataclass(frozen=True)
class ClaimRef:
    """What a task needs to check that its claim still holds (picklable, sent to Dask workers)."""
    path: str
    token: str


@dataclasses.dataclass
class Claim:
    path: Path
    token: str
    owner: dict
    beat: int = 0
    last_beat: float = 0.0           # monotonic time of our last heartbeat

    @property
    def ref(self) -> ClaimRef:
        return ClaimRef(str(self.path), self.token)


def read_claim(path: str | Path) -> dict | None:
    """The claim's content, None when there is no claim; {} when it is unreadable (being written)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except OSError:
        return {}
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        return {}
    return data if isinstance(data, dict) else {}


def holds(ref: ClaimRef) -> bool:
    """True when the claim file still carries this token."""
    data = read_claim(ref.path)
    return bool(data) and data.get("token") == ref.token


def _write_exclusive(path: Path, data: dict) -> bool:
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, FILE_MODE)
    except FileExistsError:
        return False
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(json.dumps(data))
        fh.flush()
        os.fsync(fh.fileno())
    return True


def _replace(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    tmp.write_text(json.dumps(data), encoding="utf-8")
    os.replace(tmp, path)


class ClaimBook:
    """The claims of one worker process on one store directory."""

    def __init__(self, claims_dir: str | Path, *, lease: float = 60.0, worker_id: str = "",
                 clock=time.monotonic, wall=time.time):
        self.dir = Path(claims_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.lease = float(lease)
        self.clock, self.wall = clock, wall
        self.host = socket.gethostname()
        self.worker_id = worker_id or f"{self.host}:{os.getpid()}"
        self._boot = boot_id()
        self._seen: dict[str, tuple[str, float]] = {}   # others' claims: (content, first seen unchanged)
        self.held: dict[str, Claim] = {}

    def path(self, key: str) -> Path:
        return self.dir / f"{key}{CLAIM_SUFFIX}"

    # ---- taking and giving back
    def claim(self, key: str, info: dict | None = None) -> Claim | None:
        """Claim trial *key*; None when another live worker holds it."""
        if key in self.held:
            return self.held[key]
        p = self.path(key)
        owner = {"host": self.host, "pid": os.getpid(), "boot_id": self._boot, "worker": self.worker_id,
                 "token": uuid.uuid4().hex, "claimed": self.wall(), "beat": 0, "beat_wall": self.wall(),
                 **(info or {})}
        if not _write_exclusive(p, owner):
            if not self.stale(key):
                return None
            if not self._break(key):
                return None
            if not _write_exclusive(p, owner):
                return None
        c = Claim(p, owner["token"], owner, 0, self.clock())
        self.held[key] = c
        logger.debug("claimed %s", key)
        return c

    def release(self, key: str) -> None:
        c = self.held.pop(key, None)
        if c is not None and holds(c.ref):
            c.path.unlink(missing_ok=True)

    def heartbeat(self, force: bool = False) -> list[str]:
        """Renew every held claim due (each lease/4); returns the keys of claims lost to another worker."""
        lost = []
        now = self.clock()
        for key, c in list(self.held.items()):
            if not force and now - c.last_beat < self.lease / 4:
                continue
            if not holds(c.ref):
                logger.warning("claim %s was taken over by another worker", key)
                self.held.pop(key)
                lost.append(key)
                continue
            c.beat += 1
            c.owner.update(beat=c.beat, beat_wall=self.wall())
            try:
                _replace(c.path, c.owner)
            except OSError as exc:
                logger.warning("heartbeat of %s failed: %s", key, exc)
                continue
            c.last_beat = now
        return lost

    # ---- other workers' claims
    def stale(self, key: str) -> bool:
        """True when the claim on *key* belongs to a worker that is gone (see the module doc)."""
        p = self.path(key)
        data = read_claim(p)
        if data is None:
            self._seen.pop(key, None)
            return True
        if data and self._dead_here(data):
            return True
        text = json.dumps(data, sort_keys=True)
        now = self.clock()
        seen = self._seen.get(key)
        if seen is None or seen[0] != text:
            self._seen[key] = (text, now)
            return False
        return now - seen[1] >= self.lease

    def _dead_here(self, data: dict) -> bool:
        if data.get("host") != self.host or not self._boot or data.get("boot_id") != self._boot:
            return False
        pid = data.get("pid")
        if not isinstance(pid, int) or pid == os.getpid() and data.get("worker") == self.worker_id:
            return False
        return not pid_alive(pid)

    def _break(self, key: str) -> bool:
        brk = self.dir / f"{key}{BREAK_SUFFIX}"
        mark = {"host": self.host, "pid": os.getpid(), "at": self.wall()}
        if not _write_exclusive(brk, mark):
            try:                                   # a breaker that died while breaking
                if self.wall() - brk.stat().st_mtime > max(self.lease, 30.0):
                    brk.unlink(missing_ok=True)
            except OSError:
                pass
            return False
        try:
            if not self.stale(key):                # re-check under the break file
                return False
            before = read_claim(self.path(key))
            logger.warning("taking over the stale claim on %s (was %s)", key,
                           (before or {}).get("worker", "unreadable"))
            self.path(key).unlink(missing_ok=True)
            self._seen.pop(key, None)
            return True
        finally:
            brk.unlink(missing_ok=True)
