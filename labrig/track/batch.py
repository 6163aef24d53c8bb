"""Batch tracking: every untracked trial under a session directory, in parallel, resumable.

Why: a session holds tens of 1000-frame trials and tracking one takes a
while, so ``labrig track SESSION_DIR`` runs them in worker processes
(concurrent.futures) or, for more trials than one PC can take, on a Dask
cluster (``pip install 'labrig[dask]'``; a LocalCluster by default, a
scheduler address to scale out - the workers must see the same paths).

Resumable: a trial that already has a readable tracking run is skipped; a
trial is tracked completely in memory and stored at the end by
labrig.store.trial.write_tracking_run, so an interrupted batch leaves no
half-tracked run (a group cut short while being written is not readable,
hence not counted, and the trial is tracked again into a new run). A lock
file ``<trial>.tracking.lock`` keeps two batches from writing one trial.

The tracker is ``labrig.track.pipeline.track_trial(reader, init, **options)
-> TrackingRun``; ``track_fn`` replaces it (any picklable callable with that
signature), which is how the tests run batches without the real tracker.
"""
from __future__ import annotations

import logging
import dataclasses
import errno
import os
import time
from pathlib import Path
from typing import Callable

from labrig.errors import ConfigError, LabrigError, TrackingError
from labrig.progress import Progress
from labrig.store import layout
from labrig.track.runs import track_and_store
from labrig.track.batch_args import DEFAULT_INIT_PATTERN, add_batch_arguments  # noqa: F401 (re-exported)
from labrig.track.locking import LOCK_SUFFIX, trial_lock
from labrig.track.trialfiles import init_finder, tracked_run

logger = logging.getLogger(__name__)



@dataclasses.dataclass
class TrialResult:
    path: str
    outcome: str              # "tracked" | "skipped" | "failed"
    run: str = ""             # run name written (tracked) or found (skipped)
    message: str = ""
    seconds: float = 0.0


@dataclasses.dataclass
class BatchReport:
    results: list[TrialResult]
    seconds: float

    def count(self, outcome: str) -> int:
        return sum(r.outcome == outcome for r in self.results)

    @property
    def failed(self) -> list[TrialResult]:
        return [r for r in self.results if r.outcome == "failed"]

    def trials_per_hour(self) -> float:
        n = self.count("tracked")
        return 3600.0 * n / self.seconds if self.seconds > 0 and n else 0.0


# ---------------------------------------------------------------- discovery
def find_trials(session_dir: str | Path) -> list[Path]:
    """Trial files (*.h5, not *.partial still being recorded) under *session_dir*, sorted."""
    root = Path(session_dir)
    if not root.is_dir():
        raise ConfigError(f"session directory {root} does not exist or is not a directory")
    return layout.find_trials(root)




def _busy(exc: BaseException) -> bool:
    """The trial file is locked by another process that has it open for writing (HDF5 file lock)."""
    return getattr(exc.__cause__, "errno", None) in (errno.EAGAIN, errno.EWOULDBLOCK)


# ---------------------------------------------------------------- one trial (runs in a worker)
def resolve_tracker(track_fn):
    """*track_fn*, or labrig's tracker (labrig.track.pipeline.track_trial) when None."""
    if track_fn is not None:
        return track_fn
    try:
        # lazy on purpose: the tracker compiles numba kernels at import; a batch given its
        # own track_fn (tests, a custom tracker) and the Dask client process never need it
        from labrig.track.pipeline import track_trial
    except ImportError as exc:
        raise TrackingError(f"the tracker (labrig.track.pipeline) cannot be imported: {exc}") from exc
    return track_trial


def track_one(path: str | Path, init: str | Path | None, track_fn=None, options: dict | None = None,
              clock=time.perf_counter) -> TrialResult:
    """Track one trial unless it already has a run; never raises for a bad trial (outcome 'failed')."""
    path = Path(path)
    t0 = clock()
    try:
        done = tracked_run(path)
        if done:
            return TrialResult(str(path), "skipped", done, "already tracked")
        lock = trial_lock(path)
        if lock is None:
            return TrialResult(str(path), "skipped", "", f"locked by another batch ({path.name}{LOCK_SUFFIX})")
        try:
            done = tracked_run(path)          # tracked meanwhile by a batch that just finished
            if done:
                return TrialResult(str(path), "skipped", done, "already tracked")
            fn = resolve_tracker(track_fn)
            name = track_and_store(path, init, track=fn, **(options or {})).name
        finally:
            lock.unlink(missing_ok=True)
        logger.info("tracked %s: stored %s in %.1f s", path, name, clock() - t0)
        return TrialResult(str(path), "tracked", name, "", clock() - t0)
    except LabrigError as exc:
        if _busy(exc):
            return TrialResult(str(path), "skipped", "", "busy: open for writing in another process")
        hint = "" if init is not None else " (no init file found for it)"
        logger.warning("tracking %s failed: %s%s", path, exc, hint)
        return TrialResult(str(path), "failed", "", f"{exc}{hint}", clock() - t0)
    except Exception as exc:  # noqa: BLE001 - one broken trial must not stop the batch; reported per trial
        logger.exception("tracking %s crashed", path)
        return TrialResult(str(path), "failed", "", f"{type(exc).__name__}: {exc}", clock() - t0)


# ---------------------------------------------------------------- the batch
def track_session(session_dir: str | Path, init_for=None, workers: int | None = None,
                  scheduler: str | None = None, progress: Callable | None = None, *, dask: bool = False,
                  track_fn=None, options: dict | None = None, init_pattern: str = DEFAULT_INIT_PATTERN,
                  clock=time.perf_counter) -> BatchReport:
    """Track every untracked trial under *session_dir*; returns a BatchReport.

    workers: worker processes (default: CPU count; 1 = in this process).
    dask / scheduler: run on Dask - a LocalCluster of ``workers`` processes,
    or the cluster at ``scheduler`` (e.g. ``tcp://10.0.0.5:8786``).
    progress(done, total, TrialResult) is called after each trial.
    options: keyword arguments for the tracker (method=..., params=...).
    """
    t0 = clock()
    trials = find_trials(session_dir)
    find = init_finder(init_for, init_pattern)
    workers = max(1, int(workers or os.cpu_count() or 1))
    results: list[TrialResult] = []
    total = len(trials)

    def report(r: TrialResult) -> None:
        results.append(r)
        if progress is not None:
            progress(len(results), total, r)

    todo = []
    for p in trials:                                   # cheap skip in the parent: no worker needed
        try:
            done = tracked_run(p)
        except LabrigError as exc:
            report(TrialResult(str(p), "skipped", "", "busy: open for writing in another process")
                   if _busy(exc) else TrialResult(str(p), "failed", "", str(exc)))
            continue
        if done:
            report(TrialResult(str(p), "skipped", done, "already tracked"))
        else:
            todo.append((p, find(p)))
    if dask or scheduler:
        _run_dask(todo, workers, scheduler, track_fn, options, report)
    elif workers == 1 or len(todo) <= 1:
        for p, init in todo:
            report(track_one(p, init, track_fn, options))
    else:
        _run_pool(todo, workers, track_fn, options, report)
    order = {str(p): i for i, p in enumerate(trials)}
    results.sort(key=lambda r: order.get(r.path, len(order)))
    return BatchReport(results, clock() - t0)


def _run_pool(todo, workers, track_fn, options, report) -> None:
    from concurrent.futures import ProcessPoolExecutor, as_completed
    ex = ProcessPoolExecutor(max_workers=min(workers, len(todo)))
    try:
        futures = {ex.submit(track_one, p, init, track_fn, options): p for p, init in todo}
        for fut in as_completed(futures):
            try:
                report(fut.result())
            except Exception as exc:  # noqa: BLE001 - a worker died (killed, out of memory)
                report(TrialResult(str(futures[fut]), "failed", "", f"worker died: {type(exc).__name__}: {exc}"))
    except BaseException:
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    ex.shutdown(wait=True)


def _dask():
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise ConfigError("running the batch on Dask needs dask.distributed: pip install 'labrig[dask]'") from exc
    return Client, LocalCluster, as_completed


def _run_dask(todo, workers, scheduler, track_fn, options, report) -> None:
    Client, LocalCluster, as_completed = _dask()
    cluster = None
    try:
        if scheduler and scheduler != "local":
            client = Client(scheduler, timeout="20s")
        else:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
            client = Client(cluster)
    except (OSError, TimeoutError) as exc:
        raise ConfigError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from exc
    try:
        futures = [client.submit(track_one, str(p), None if i is None else str(i), track_fn, options,
                                 pure=False, key=f"labrig-track-{p.name}-{os.getpid()}-{k}")
                   for k, (p, i) in enumerate(todo)]
        paths = {f.key: str(p) for f, (p, _) in zip(futures, todo)}
        for fut in as_completed(futures):
            try:
                report(fut.result())
            except Exception as exc:  # noqa: BLE001 - a Dask worker died or lost the task
                report(TrialResult(paths[fut.key], "failed", "", f"dask task failed: {type(exc).__name__}: {exc}"))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------- CLI glue (used by `labrig track DIR`)
def progress_bar(stream=None, enabled: bool = True) -> Callable:
    """A progress(done, total, result) callback (labrig.progress: a bar on a terminal, lines in logs)."""
    bar = Progress("trials", stream=stream, enabled=enabled)

    def cb(done: int, total: int, r: TrialResult) -> None:
        bar(done, total, f"{Path(r.path).name}: {r.outcome}")
    return cb


def run_batch(args, options: dict | None = None, track_fn=None) -> int:
    """Run ``labrig track SESSION_DIR``; 0 when every trial is tracked or skipped, 1 when some failed."""
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers must be at least 1, got {args.workers}")
    init = getattr(args, "init", None)
    rep = track_session(getattr(args, "session_dir", None) or args.trial, init_for=init, workers=args.workers,
                        scheduler=args.scheduler, dask=args.dask,
                        progress=progress_bar(enabled=not getattr(args, "quiet", False)), track_fn=track_fn,
                        options=options, init_pattern=args.init_pattern)
    summary = (f"{len(rep.results)} trials: {rep.count('tracked')} tracked, {rep.count('skipped')} skipped "
               f"(already tracked or locked), {rep.count('failed')} failed in {rep.seconds:.1f} s"
               + (f" ({rep.trials_per_hour():.0f} trials/h)" if rep.count("tracked") else ""))
    print(summary)  # noqa: T201 (run_batch is the `labrig track DIR` handler: this is its output)
    for r in rep.failed:
        print(f"  FAILED {r.path}: {r.message}")  # noqa: T201
    return 1 if rep.failed else 0
