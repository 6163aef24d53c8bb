"""One labrig run per trial: the lock file ``<trial>.tracking.lock`` beside the trial.

A batch, the lab worker and ``labrig track`` take it before any work, so a second run on the same
trial refuses at once and names who holds it; a lock left by a dead process of this host is taken over
(another host's lock never is: its process cannot be checked from here).
"""
from __future__ import annotations

import os
import socket
from pathlib import Path

from labrig.store.pids import is_zombie, pid_alive  # noqa: F401  (is_zombie: locking's API)

LOCK_SUFFIX = ".tracking.lock"
"""Suffix of the lock file beside a trial being tracked."""


def lock_holder(path: str | Path) -> str:
    """Who holds the trial's lock ("host pid"), or "" when it is not locked or unreadable."""
    try:
        return Path(str(path) + LOCK_SUFFIX).read_text().strip()
    except OSError:
        return ""


def trial_lock(path: str | Path) -> Path | None:
    """Create the trial's lock file; None when another live batch holds it."""
    path = Path(path)
    lock = path.with_name(path.name + LOCK_SUFFIX)
    me = f"{socket.gethostname()} {os.getpid()}\n"
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            if is_stale(lock):
                lock.unlink(missing_ok=True)
                continue
            return None
        with os.fdopen(fd, "w") as fh:
            fh.write(me)
        return lock
    return None


def is_stale(lock: Path) -> bool:
    """A lock left by a dead process of this host (another host's lock is never taken over)."""
    try:
        host, pid_text = lock.read_text().split()
        pid = int(pid_text)
    except (OSError, ValueError):
        return False
    if host != socket.gethostname():
        return False
    return not pid_alive(pid)
