"""The service's records in the store: ``DATA/.labrig/`` beside the trials.

    DATA/.labrig/inbox/<time>-<id>.json   a recorder saved a trial (labrig.service.inbox)
    DATA/.labrig/claims/<key>.claim       a worker is tracking the trial (labrig.service.claims)
    DATA/.labrig/state/<key>.json         failed attempts of a trial: count, errors, next try;
                                          or the paws its automatic start needs clicked

The trial key is the trial's path relative to DATA with ``/`` written ``__``,
so every file names its trial. Everything is a small file written by rename,
readable from every rig and the analysis server; nothing lives only in a
worker's memory, which is why a worker can be stopped, upgraded and started
again without losing queued work (the queue is the set of untracked trials).
"""
from __future__ import annotations

import hashlib
import json
import os
import uuid
from pathlib import Path

SERVICE_DIR = ".labrig"
MAX_ERRORS_KEPT = 5


def service_dir(data_dir: str | Path) -> Path:
    return Path(data_dir) / SERVICE_DIR


def subdir(data_dir: str | Path, name: str, create: bool = True) -> Path:
    """DATA/.labrig/<name>; created only by the worker (listing a store never writes to it)."""
    d = service_dir(data_dir) / name
    if create:
        d.mkdir(parents=True, exist_ok=True)
    return d


def trial_key(data_dir: str | Path, trial: str | Path) -> str:
    """A file-name-safe key naming the trial (its path under DATA)."""
    root = Path(data_dir).resolve()
    p = Path(trial).resolve()
    try:
        rel = p.relative_to(root).as_posix()
    except ValueError:
        rel = p.as_posix().lstrip("/")
    key = rel.replace("/", "__")
    if len(key) > 180:                      # file-name limits: keep the end, add a hash
        key = key[-160:] + "-" + hashlib.sha1(rel.encode()).hexdigest()[:12]
    return key


def write_json(path: Path, data: dict) -> None:
    """Write by rename: a reader on another machine sees the old or the new file, never half of one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str), encoding="utf-8")
    os.replace(tmp, path)


def read_json(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except (OSError, json.JSONDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


class AttemptRecords:
    """Failed attempts per trial (DATA/.labrig/state); a tracked trial has none."""

    def __init__(self, data_dir: str | Path, create: bool = True):
        self.dir = subdir(data_dir, "state", create)

    def path(self, key: str) -> Path:
        return self.dir / f"{key}.json"

    def get(self, key: str) -> dict:
        return read_json(self.path(key)) or {}

    def failed(self, key: str, error: str, when: float, next_try: float, host: str) -> dict:
        rec = self.get(key)
        rec["attempts"] = int(rec.get("attempts", 0)) + 1
        rec["errors"] = (list(rec.get("errors", [])) + [{"at": when, "host": host, "error": error}])[-MAX_ERRORS_KEPT:]
        rec["last_error"] = error
        rec["next_try"] = next_try
        write_json(self.path(key), rec)
        return rec

    def needs_clicks(self, key: str, paws: str, suggestion: str, when: float) -> dict:
        """The automatic start was unsure of *paws*: the trial waits for an init file (not a failure)."""
        rec = {"needs_clicks": paws, "suggestion": suggestion, "at": when}
        write_json(self.path(key), rec)
        return rec

    def clear(self, key: str) -> None:
        self.path(key).unlink(missing_ok=True)

    def all(self) -> dict[str, dict]:
        out = {}
        for p in (self.dir.glob("*.json") if self.dir.is_dir() else ()):
            rec = read_json(p)
            if rec is not None:
                out[p.stem] = rec
        return out
