"""The unit of work run on a Dask worker: track one claimed trial and store the run with its provenance.

``track_and_store`` is a plain picklable function (Dask sends it to worker
processes by reference, so labrig must be importable there - the same
version, see docs/lab-service.md). It raises on failure; the lab worker counts
the attempt and stores the error. Before writing, it checks that its claim
still holds and that no run appeared meanwhile, so a trial gets one run even
when a worker presumed dead wakes up.

A trial without an init file starts from the automatic start
(labrig.track.autostart.find_paws). When it is unsure of a paw, nothing is
tracked: the sure paws are written to ``{stem}.auto-init.csv`` beside the trial
(a start for the user's clicks, never read as an init file by the scan) and
the result says "needs clicks" with the paws and their cameras.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import logging
import os
import socket
import time
from pathlib import Path

from labrig import __version__
from labrig.errors import TrackingError, TrialFileError
from labrig.service.claims import ClaimRef, holds
from labrig.store.trial import open_trial, write_tracking_run
from labrig.track.batch import resolve_tracker
from labrig.track.service import auto_init_path, automatic_start

logger = logging.getLogger(__name__)


class ClaimLostError(TrackingError):
    """Another worker took the trial over while this one was tracking it (this run is not stored)."""


def _iso(t: float) -> str:
    return _dt.datetime.fromtimestamp(t, _dt.timezone.utc).isoformat(timespec="milliseconds")


def file_digest(path: str | Path | None) -> str:
    if path is None:
        return ""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return ""
    return h.hexdigest()


def template_file(options: dict) -> str:
    """The stride-template file the tracker uses (its default file unless options name one)."""
    t = options.get("templates")
    if isinstance(t, (str, Path)):
        return str(t)
    if t is not None:
        return "(templates given in memory)"
    try:
        from labrig.track import templates as _templates
        return str(Path(_templates.__file__).with_name("data") / _templates.DEFAULT_FILE)
    except ImportError:
        return ""


def _params_dict(params) -> dict:
    if params is None:
        return {}
    if dataclasses.is_dataclass(params):
        return dataclasses.asdict(params)
    return dict(params)


def track_and_store(trial: str, init: str | None, claim: ClaimRef, options: dict | None = None,
                    track_fn=None, timing: dict | None = None) -> dict:
    """Track *trial* from *init*, store the run (provenance attached); returns a result dict."""
    from labrig.service.scan import latest_run     # scan imports nothing of this module
    options = dict(options or {})
    timing = dict(timing or {})
    t_start = time.time()
    host = socket.gethostname()
    fn = resolve_tracker(track_fn)
    with open_trial(trial) as reader:
        n_frames = reader.n_frames
        start = init
        if init is None:
            start, unsure = automatic_start(trial, reader)
            if start is None:
                return {"outcome": "needs clicks", "paws": ", ".join(unsure),
                        "suggestion": str(auto_init_path(trial)), "host": host}
        run = fn(reader, start, **options)
    if not hasattr(run, "xy") or not hasattr(run, "status"):
        raise TrackingError(f"the tracker returned {type(run).__name__}, not a TrackingRun")
    t_tracked = time.time()
    if not holds(claim):
        raise ClaimLostError(f"the claim on {Path(trial).name} was taken over while tracking; run not stored")
    done = latest_run(trial)
    if done:
        return {"outcome": "already", "run": done, "host": host}
    tmpl = template_file(options) if options.get("method", "full") == "full" else ""
    prov = {
        "worker_host": host, "worker_pid": os.getpid(), "labrig_version": __version__,
        "dask_worker": _dask_worker_address(), "service_worker": timing.pop("service_worker", ""),
        "claim_token": claim.token, "attempt": timing.pop("attempt", 1),
        "method": options.get("method", getattr(run, "method", "")),
        "parameters": _params_dict(options.get("params")) or dict(getattr(run, "params", {}) or {}),
        "init_file": init or f"automatic start ({auto_init_path(trial).name})",
        "init_sha256": file_digest(init or auto_init_path(trial)),
        "template_file": tmpl, "template_sha256": file_digest(tmpl) if tmpl and Path(tmpl).is_file() else "",
        "frames": n_frames, "track_s": round(t_tracked - t_start, 3),
        "started": _iso(t_start), "tracked": _iso(t_tracked),
    }
    saved = timing.get("saved")
    for k, v in timing.items():
        prov[k] = _iso(v) if isinstance(v, float) and k in ("saved", "queued", "claimed") else v
    t_store = time.time()
    prov["stored"] = _iso(t_store)
    if isinstance(saved, float) and saved > 0:
        prov["delay_s"] = round(t_store - saved, 3)
    name = _write(trial, run, prov, claim)
    return {"outcome": "tracked", "run": name, "host": host, "provenance": prov}


def _write(trial: str, run, prov: dict, claim: ClaimRef, tries: int = 20, wait: float = 0.5) -> str:
    """Store the run; a trial open elsewhere at this moment (HDF5 file lock: `labrig ls` on a rig, the
    TUI, another worker classifying it) is tried again for ~10 s before the attempt counts as failed."""
    from labrig.service.scan import latest_run
    for _ in range(tries - 1):
        try:
            return write_tracking_run(trial, run, provenance=prov)
        except TrialFileError as exc:
            logger.info("%s is busy (%s); storing its run again in %.1f s", Path(trial).name, exc, wait)
            time.sleep(wait)
            if not holds(claim):
                raise ClaimLostError(f"the claim on {Path(trial).name} was taken over; run not stored") from exc
            if latest_run(trial):
                raise ClaimLostError(f"{Path(trial).name} got a run from elsewhere meanwhile") from exc
    return write_tracking_run(trial, run, provenance=prov)


def _dask_worker_address() -> str:
    try:
        from distributed import get_worker
        return str(get_worker().address)
    except (ImportError, ValueError):
        return ""
