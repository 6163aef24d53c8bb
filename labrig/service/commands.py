"""``labrig worker DATA``: the long-running lab worker (argument parsing only; see labrig.service.worker)."""
from __future__ import annotations

import json
import logging
import signal
import threading
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("worker", help="track every saved trial of a lab store, on Dask, until stopped",
                       description="Finds complete, untracked trials under DATA (a recorder's notification "
                                   "or the periodic scan), tracks each on Dask and stores the run in the trial "
                                   "file. Several workers may share one store; see docs/lab-service.md.")
    p.add_argument("data", type=Path, help="the lab store (data directory shared by the rigs)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="Dask scheduler (tcp://HOST:8786); default: a LocalCluster on this machine")
    p.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: CPU count)")
    p.add_argument("--retries", type=int, default=3, help="attempts per trial before it is listed as failed")
    p.add_argument("--scan-interval", type=float, default=30.0, help="s between full scans of the store")
    p.add_argument("--poll", type=float, default=1.0, help="s between looks at the inbox")
    p.add_argument("--lease", type=float, default=60.0,
                   help="s without a heartbeat after which another worker takes a trial over")
    p.add_argument("--backoff", type=float, default=30.0, help="s before the first retry of a failed trial")
    p.add_argument("--method", default="full", choices=["full", "slic3d", "slic2d"])
    p.add_argument("--params", default=None, help="tracker parameters as JSON (overrides the defaults)")
    p.add_argument("--tracker", default=None, metavar="MODULE:FUNCTION",
                   help="another tracker with the signature of labrig.track.pipeline.track_trial "
                        "(importable on every Dask worker)")
    p.add_argument("--no-autostart", action="store_true",
                   help="track only trials with an init file (default: the others start from the automatic "
                        "start, and those it is unsure of are listed 'needs clicks')")
    p.add_argument("--until-idle", action="store_true", help="exit when nothing is left to track")
    p.add_argument("--retry-failed", action="store_true", help="forget the failed attempts first")
    p.add_argument("--log-level", default="INFO")
    p.set_defaults(func=_worker)


def _worker(args) -> int:
    from labrig.errors import ConfigError
    from labrig.service.executors import DaskExecutor
    from labrig.service.state import AttemptRecords
    from labrig.service.worker import LabWorker, WorkerSettings
    from labrig.track.params import TrackParams
    logging.basicConfig(level=getattr(logging, str(args.log_level).upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    if args.retries < 1 or args.poll <= 0 or args.scan_interval <= 0 or args.lease <= 0:
        raise ConfigError("--retries must be >= 1 and --poll, --scan-interval, --lease positive")
    try:
        params = TrackParams.from_dict(json.loads(args.params) if args.params else {})
    except json.JSONDecodeError as exc:
        raise ConfigError(f"--params is not valid JSON: {exc}") from exc
    settings = WorkerSettings(retries=args.retries, lease=args.lease, scan_interval=args.scan_interval,
                              poll=args.poll, backoff=args.backoff,
                              options={"method": args.method, "params": params},
                              track_fn=_tracker(args.tracker) if args.tracker else None,
                              autostart=not args.no_autostart)
    if not args.data.is_dir():
        raise ConfigError(f"lab store {args.data} does not exist or is not a directory")
    if args.retry_failed:
        rec = AttemptRecords(args.data)
        for key in rec.all():
            rec.clear(key)
    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    ex = DaskExecutor(args.scheduler, args.workers)
    try:
        out = LabWorker(args.data, ex, settings).run(stop, until_idle=args.until_idle)
    finally:
        ex.close()
    n_ok = sum(o.outcome == "tracked" for o in out)
    n_bad = sum(o.outcome == "failed" for o in out)
    n_click = sum(o.outcome == "needs clicks" for o in out)
    logging.getLogger(__name__).info("lab worker stopped: %d trials tracked, %d failed attempts, %d need clicks",
                                     n_ok, n_bad, n_click)
    return 0


def _tracker(spec: str):
    import importlib
    from labrig.errors import ConfigError
    mod, _, name = spec.partition(":")
    try:
        fn = getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise ConfigError(f"--tracker {spec!r}: cannot import it ({exc}); give MODULE:FUNCTION") from exc
    if not callable(fn):
        raise ConfigError(f"--tracker {spec!r} is not a function")
    return fn
