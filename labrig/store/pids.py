"""Is a process of this host alive? Used wherever a file says which process holds it.

Why it exists: a lock, a claim or a frame spool left by a process that died must
be taken over or cleaned up, and one that a live process holds must not. A zombie
(killed, not reaped: a container whose init does not reap) answers signals but
will never let go, so it counts as dead.
"""
from __future__ import annotations

import os
from pathlib import Path


def is_zombie(pid: int) -> bool:
    """True when pid has exited but was not reaped yet."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False                       # no /proc (not Linux): trust the signal
    return stat.rpartition(")")[2].split()[:1] in (["Z"], ["X"])


def pid_alive(pid: int) -> bool:
    """True when process *pid* of this host exists and is not a zombie (another user's process: alive)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return not is_zombie(pid)
