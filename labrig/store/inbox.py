"""The store's inbox: a recorder says "trial saved" and a lab worker picks it up at once.

``notify_saved(trial)`` drops a small JSON file into ``DATA/.labrig/inbox/``
(created by rename, so a reader on another machine never sees half of it). The
lab worker (labrig.service) drains the inbox every second or so; its periodic
scan of the whole store finds the same trials anyway, so a lost or late
notification costs only time, never a trial. No inotify: it does not see
files written by another NFS client.

DATA is found as the nearest parent of the trial that has a ``.labrig``
directory, else the ``data_dir`` given (the recorder passes its config's), else
the layout's ``DATA/<subject>/<session>/<trial>.h5`` (three levels up).
"""
from __future__ import annotations

import json
import logging
import os
import socket
import time
import uuid
from pathlib import Path

logger = logging.getLogger(__name__)

SERVICE_DIR = ".labrig"
INBOX = "inbox"


def store_root(trial: str | Path, data_dir: str | Path | None = None) -> Path:
    """The lab store (DATA) a trial file belongs to."""
    trial = Path(trial).resolve()
    for parent in trial.parents:
        if (parent / SERVICE_DIR).is_dir():
            return parent
    if data_dir is not None:
        d = Path(data_dir).resolve()
        if d == trial.parent or d in trial.parents:
            return d
    return trial.parents[2] if len(trial.parents) > 2 else trial.parent


def notify_saved(trial: str | Path, data_dir: str | Path | None = None, wall=time.time) -> Path | None:
    """Tell the store's workers that *trial* was saved; never raises (the scan is the fallback)."""
    try:
        root = store_root(trial, data_dir)
        inbox = root / SERVICE_DIR / INBOX
        inbox.mkdir(parents=True, exist_ok=True)
        now = wall()
        note = {"trial": str(Path(trial).resolve().relative_to(root)), "saved": now,
                "host": socket.gethostname(), "pid": os.getpid()}
        name = f"{now:017.6f}-{uuid.uuid4().hex[:8]}.json"
        tmp = inbox / f".{name}.tmp"
        tmp.write_text(json.dumps(note), encoding="utf-8")
        os.replace(tmp, inbox / name)
        return inbox / name
    except (OSError, ValueError) as exc:
        logger.warning("could not notify the lab store that %s was saved (the worker's scan will find it): %s",
                       trial, exc)
        return None


def drain(data_dir: str | Path) -> list[tuple[Path, float]]:
    """Read and remove the inbox's notifications: [(trial path, saved time)], oldest first."""
    inbox = Path(data_dir) / SERVICE_DIR / INBOX
    out = []
    try:
        names = sorted(p for p in inbox.iterdir() if p.suffix == ".json" and not p.name.startswith("."))
    except FileNotFoundError:
        return out
    for p in names:
        try:
            note = json.loads(p.read_text(encoding="utf-8"))
            out.append((Path(data_dir) / note["trial"], float(note.get("saved", 0.0))))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            logger.warning("ignoring a bad inbox notification %s: %s", p.name, exc)
        p.unlink(missing_ok=True)
    return out
