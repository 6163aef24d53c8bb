"""Finding work in the lab store: which trials are complete and untracked, and what each one waits for.

A periodic scan walks ``DATA`` (``os.scandir`` via rglob: plain directory
listings, which work on NFS and SMB where inotify sees nothing written by other
machines). A trial is work when it is complete (not ``.partial``, its writer
finished), has no readable tracking run, is calibrated, is not claimed by a live worker
and has not used up its attempts. It is tracked from its init file
(``{stem}.init.csv`` beside it, or ``init.csv`` in its directory) when it has
one, otherwise from the automatic start (labrig.track.autostart, run by the
task); a trial whose automatic start was unsure of a paw is listed "needs
clicks: PAWS" and waits, without counting as a failure, until someone writes
its init file (the TUI's Track screen or a CSV). A cache of (size, mtime)
keeps finished trials from being reopened on every scan. A trial without a
calibration waits (listed so) and is looked at again at the next scan.
"""
from __future__ import annotations

import dataclasses
import logging
import os
import time
from pathlib import Path

from labrig.track.batch import init_finder, tracked_run
from labrig.track.batch_args import DEFAULT_INIT_PATTERN
from labrig.errors import LabrigError
from labrig.service.claims import CLAIM_SUFFIX, read_claim
from labrig.service.state import SERVICE_DIR, AttemptRecords, subdir, trial_key
from labrig.store.trial import open_trial

logger = logging.getLogger(__name__)

# states of a trial, as `labrig ls` and the Track screen show them
INCOMPLETE, UNREADABLE, DONE, WAITING_CAL, WAITING_INIT, RUNNING, FAILED, QUEUED, NEEDS_CLICKS = (
    "incomplete", "unreadable", "done", "waiting for calibration", "waiting for init", "running", "failed", "queued",
    "needs clicks")
AUTO_START = "automatic start"


def latest_run(path: str | Path) -> str | None:
    """Name of the trial's latest readable tracking run (None: untracked)."""
    return tracked_run(path)


@dataclasses.dataclass
class TrialState:
    path: Path
    key: str
    state: str
    detail: str = ""         # run name, host, reason
    init: Path | None = None
    attempts: int = 0

    @property
    def label(self) -> str:
        """One cell of `labrig ls`: 'done run_001', 'running on HOST', 'failed: reason'..."""
        if self.state == DONE:
            return f"done {self.detail}"
        if self.state == RUNNING:
            return f"running on {self.detail}"
        if self.state in (FAILED, UNREADABLE, NEEDS_CLICKS):
            return f"{self.state}: {self.detail}"
        if self.state == QUEUED and self.detail:
            return f"queued ({self.detail})"
        return self.state


def trial_files(data_dir: str | Path) -> list[Path]:
    """Finished trial files under DATA (the service's own directory skipped)."""
    root = Path(data_dir)
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d != SERVICE_DIR)
        out.extend(Path(dirpath) / f for f in sorted(filenames) if f.endswith(".h5"))
    return out


class Classifier:
    """Works out each trial's state; keeps a cache of trials already done."""

    def __init__(self, data_dir: str | Path, *, retries: int = 3, init_pattern: str = DEFAULT_INIT_PATTERN,
                 create: bool = True, autostart: bool = True):
        self.root = Path(data_dir)
        self.retries = retries
        self.autostart = autostart
        self.find_init = init_finder(None, init_pattern)
        self.records = AttemptRecords(data_dir, create)
        self.claims_dir = subdir(data_dir, "claims", create)
        self._done: dict[Path, tuple[int, int, str]] = {}
        self._last_counts: dict[str, int] | None = None

    def classify(self, path: Path, records: dict | None = None, *, ignore_claim: bool = False) -> TrialState:
        key = trial_key(self.root, path)
        try:
            st = path.stat()
        except OSError as exc:
            return TrialState(path, key, UNREADABLE, str(exc))
        cached = self._done.get(path)
        if cached and cached[:2] == (st.st_size, st.st_mtime_ns):
            return TrialState(path, key, DONE, cached[2])
        try:
            with open_trial(path) as r:
                complete, reason, runs = r.complete, r.reason, r.tracking_runs()
                calibrated = complete and r.calibration is not None
            run = latest_run(path) if complete and runs else None      # validates the run: only if there is one
        except LabrigError as exc:
            return TrialState(path, key, UNREADABLE, str(exc).replace(str(path), path.name)[:200])
        if not complete:
            return TrialState(path, key, INCOMPLETE, reason)
        if run:
            self._done[path] = (st.st_size, st.st_mtime_ns, run)
            return TrialState(path, key, DONE, run)
        if not calibrated:
            return TrialState(path, key, WAITING_CAL)
        claim = None if ignore_claim else read_claim(self.claims_dir / f"{key}{CLAIM_SUFFIX}")
        if claim is not None:
            host = (claim or {}).get("host", "?")
            age = time.time() - float((claim or {}).get("beat_wall", time.time()))
            return TrialState(path, key, RUNNING, host + (f" (no heartbeat for {age:.0f} s)" if age > 120 else ""))
        rec = records.get(key, {}) if records is not None else self.records.get(key)
        attempts = int(rec.get("attempts", 0))
        if attempts >= self.retries:
            return TrialState(path, key, FAILED, str(rec.get("last_error", "?"))[:200], attempts=attempts)
        init = self.find_init(path)
        if init is None and not self.autostart:
            return TrialState(path, key, WAITING_INIT, attempts=attempts)
        if init is None and rec.get("needs_clicks"):
            return TrialState(path, key, NEEDS_CLICKS, str(rec["needs_clicks"])[:200], attempts=attempts)
        detail = f"retry {attempts + 1}/{self.retries} after: {rec.get('last_error', '')[:120]}" if attempts else ""
        if init is None:
            detail = AUTO_START + (f", {detail}" if detail else "")
        return TrialState(path, key, QUEUED, detail, init=init, attempts=attempts)

    def scan(self) -> list[TrialState]:
        t0 = time.perf_counter()
        records = self.records.all()
        out = [self.classify(p, records) for p in trial_files(self.root)]
        counts: dict[str, int] = {}
        for st in out:
            counts[st.state] = counts.get(st.state, 0) + 1
        logger.log(logging.INFO if counts != self._last_counts else logging.DEBUG,
                   "scan of %s: %d trials (%s) in %.2f s", self.root, len(out),
                   ", ".join(f"{k} {v}" for k, v in sorted(counts.items())), time.perf_counter() - t0)
        self._last_counts = counts
        return out
