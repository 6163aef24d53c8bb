"""CLI sub-commands of labrig.track: ``labrig track TRIAL ...`` and ``labrig track-template ...``.

``labrig track TRIAL --init INIT.csv [--corrections CORR.csv] [--from-frame F]
[--method full|slic3d|slic2d]`` tracks a trial file and stores a new tracking
run in it (never overwriting). ``labrig track template`` builds the front/hind
stride templates from a tracked run (or from the simulated rig's ground truth,
which is how the default pair in labrig/track/data was made).
"""
from __future__ import annotations

import json
import argparse
import sys
from typing import TYPE_CHECKING

from labrig.errors import ConfigError, TrackingError
from labrig.progress import progress_for

if TYPE_CHECKING:
    from labrig.track.params import TrackParams


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add this area's sub-commands to the labrig parser."""
    p = subparsers.add_parser("track", help="track the four paws of a trial (or: labrig track template ...)",
                              description="Track paws in TRIAL.h5 and store a new tracking run in it. "
                                          "'labrig track template ...' builds stride templates.")
    p.add_argument("trial", help="trial file (.h5), a session directory (tracks every untracked trial "
                                 "in it, in parallel), or the word 'template'")
    p.add_argument("rest", nargs="*", help="for 'template': the tracked trial file(s) (omit with --sim)")
    p.add_argument("--init", help="CSV camera,paw,frame,x,y with the first-frame positions (omit: found "
                                 "automatically; the unsure paws are named and asked for)")
    p.add_argument("--corrections", help="CSV of corrections (same columns, later frames)")
    p.add_argument("--from-frame", type=int, default=None,
                   help="re-track the latest saved run from this frame (0: from its first frame, its clicks "
                        "with --init/--corrections over them)")
    p.add_argument("--method", choices=("full", "slic3d", "slic2d"), default="full")
    p.add_argument("--config", default=None, help="rig.toml whose [tracking] section gives the parameters")
    p.add_argument("--params", help="JSON object of tracking parameters to override")
    t = p.add_argument_group("template options (labrig track template [TRIAL] -o OUT.npz)")
    t.add_argument("-o", "--output", help="output .npz of the templates")
    t.add_argument("--run", default=None, help="tracking run name (default: latest)")
    t.add_argument("--camera", default="1", help="camera (1-4 or name) whose strides are used")
    t.add_argument("--sim", action="store_true", help="use the simulated rig's ground truth")
    t.add_argument("--seed", type=int, nargs="+", default=[0], help="simulated rig seed(s) (with --sim)")
    t.add_argument("--bins", type=int, default=1,
                   help="templates per paw, one per group of stride lengths (default 1: the paper's one "
                        "template of regular strides; more measured worse on the simulated rig)")
    t.add_argument("--frames", type=int, default=1000, help="simulated frames (with --sim)")
    from labrig.track.batch_args import add_batch_arguments
    add_batch_arguments(p)
    p.set_defaults(func=_track)


def _params(args: argparse.Namespace) -> "TrackParams":
    """Tracker parameters: the tracker's defaults, or rig.toml's [tracking] (--config), then --params."""
    from labrig.track.params import TrackParams
    try:
        overrides = json.loads(args.params) if args.params else {}
    except json.JSONDecodeError as exc:
        raise ConfigError(f"--params is not valid JSON: {exc}") from exc
    if not isinstance(overrides, dict):
        raise ConfigError("--params must be a JSON object, e.g. '{\"superpixels\": \"skimage\"}'")
    if getattr(args, "config", None):
        from labrig.config import load_config
        return TrackParams.from_config(load_config(args.config).tracking, **overrides)
    return TrackParams.from_dict(overrides)


def _track(args: argparse.Namespace) -> int:
    if args.trial == "template":
        return _template(args)
    if args.rest:
        raise ConfigError(f"unexpected arguments: {' '.join(args.rest)}")
    from pathlib import Path
    if Path(args.trial).is_dir():
        if args.from_frame is not None or args.corrections:
            raise ConfigError("--from-frame and --corrections apply to one trial file, not a session directory")
        # CLI handler: imported when the command runs, not when the parser is built
        from labrig.track.batch import run_batch
        return run_batch(args, options={"method": args.method, "params": _params(args)})
    from labrig.track.service import track_and_store
    from labrig.store.trial import list_tracking_runs, read_tracking_run
    params = _params(args)
    prior = None
    if args.from_frame is not None:
        runs = list_tracking_runs(args.trial)
        if not runs:
            raise TrackingError(f"{args.trial} has no tracking run to resume from")
        prior = read_tracking_run(args.trial)
        prior.params.setdefault("run_name", runs[-1])
    from labrig.track.locking import LOCK_SUFFIX, lock_holder, trial_lock
    lock = trial_lock(Path(args.trial))   # before any work: a second run on this trial refuses at once
    if lock is None:
        holder = lock_holder(args.trial)
        raise TrackingError(f"another labrig run holds {args.trial} ({holder or 'lock'}: {args.trial}{LOCK_SUFFIX}); "
                            "wait for it to finish")
    progress = None
    try:
        init = args.init
        if args.from_frame is None and not init:
            init = _automatic_start(args.trial)    # finds the paws itself; asks only for the unsure ones
        progress = progress_for(args, "tracking")
        stored = track_and_store(args.trial, init, method=args.method, params=params,
                                 corrections=args.corrections, from_run=prior, from_frame=args.from_frame,
                                 progress=progress)
    finally:
        if progress is not None:
            progress.close()
        lock.unlink(missing_ok=True)
    run, name = stored.run, stored.name
    counts = ", ".join(f"{k} {v}" for k, v in run.status_counts().items() if v)
    print(f"{args.trial}: stored {name} ({args.method}, {run.runtime_s:.1f} s): {counts}")
    return 0


def _automatic_start(trial: str):
    """The init points found without a click (the use case labrig.track.service.automatic_start, as the
    lab worker and the Track screen use it), or an error naming the unsure paws and the file to complete."""
    from labrig.track.service import auto_init_path, automatic_start, init_path
    points, unsure = automatic_start(trial, report=lambda text: print(text, file=sys.stderr))
    found = auto_init_path(trial)
    if unsure:
        which = ", ".join(unsure)
        raise TrackingError(f"automatic start is unsure of {which}: the sure paws are in {found}; add clicks for "
                            f"{which} (the TUI's Review screen starts from that file, or save a completed copy "
                            f"as {init_path(trial)}) and run labrig track {trial} --init {init_path(trial)}")
    print(f"automatic start: all four paws found (written to {found})", file=sys.stderr)
    return points


def _template(a: argparse.Namespace) -> int:
    if not a.output:
        raise ConfigError("labrig track template needs -o OUT.npz")
    if a.bins < 1:
        raise ConfigError("--bins must be >= 1")
    from labrig.conventions import PAWS
    from labrig.track.templates import build_bank, build_template, save_templates
    if a.sim:
        from labrig.sim.rig import SimRig
        sources = []
        for seed in a.seed:
            rig = SimRig(seed=seed, n_frames=a.frames)
            sources.append((rig.camera_names, rig.sides, rig.truth.uv))
        what = f"simulated rig seed {', '.join(map(str, a.seed))} ground truth"
    else:
        if not a.rest:
            raise ConfigError("give tracked trial file(s) or --sim")
        from labrig.store.trial import open_trial, read_tracking_run
        sources = []
        for path in a.rest:
            run = read_tracking_run(path, a.run)
            sources.append((run.camera_names, [c.side for c in open_trial(path).cameras], run.xy))
        what = f"{', '.join(a.rest)} {a.run or 'latest run'}"
    series = {"front": [], "hind": []}
    for names, sides, uv in sources:
        c = names.index(a.camera) if a.camera in names else (int(a.camera) - 1 if a.camera.isdigit() else -1)
        if not 0 <= c < len(names):
            raise ConfigError(f"no camera {a.camera}")
        for kind in series:
            p = PAWS.index(f"{kind}_{sides[c]}")
            series[kind].append((uv[:, c, p, 0], uv[:, c, p, 1]))
    if a.bins == 1 and len(sources) == 1:      # the paper's way: up to ten regular strides of one trial
        banks = {kind: [build_template(*s[0], name=f"{kind} {what}")] for kind, s in series.items()}
    else:
        banks = {kind: build_bank(s, n_bins=a.bins, name=kind) for kind, s in series.items()}
    save_templates(a.output, banks["front"], banks["hind"])
    for kind, bank in banks.items():
        print(f"{kind}: " + "; ".join(t.name.removeprefix(kind + " ") for t in bank))
    print(f"wrote {a.output} from {what}")
    return 0
