"""CLI: ``labrig export TRIAL.h5 --format tidy|dltdv|dlc|gait|video [--run NAME] -o DIR``."""
from __future__ import annotations

import sys
from pathlib import Path

from labrig.errors import ConfigError


def _frames(text: str | None) -> slice | None:
    if not text:
        return None
    try:
        a, _, b = text.partition(":")
        return slice(int(a) if a else None, int(b) if b else None)
    except ValueError:
        raise ConfigError(f"--frames must look like START:STOP (e.g. 0:200), got {text!r}") from None


def _run(args) -> int:
    from labrig.export.api import FORMATS, export_trial
    formats = list(FORMATS) if args.format == "all" else [args.format]
    if args.frames and args.format in ("tidy", "dltdv", "dlc"):
        raise ConfigError(f"--frames applies to gait and video only; {args.format} tables always hold every "
                          "frame (row = frame number)")
    trial = Path(args.trial)
    out = Path(args.output) if args.output else trial.parent / f"{trial.stem}_export"
    if out.is_dir() and any(out.iterdir()) and not args.force:
        raise ConfigError(f"output directory {out} already has files; labrig does not overwrite outputs: "
                          "choose another -o or use --force")
    opts = {"frames": _frames(args.frames)}
    for fmt in formats:
        extra = dict(opts)
        if fmt == "video":
            extra.update(camera=args.camera, scale=args.scale, fps=args.fps, progress=_bar("video"))
        paths = export_trial(args.trial, fmt, out, run=args.run, **extra)
        if fmt == "video":
            print(file=sys.stderr)
        for p in paths:
            print(p)
    return 0


def _bar(label: str):
    def cb(done: int, total: int) -> None:
        if done == total or done % 10 == 0:
            w = 30
            k = int(w * done / total)
            print(f"\r{label} [{'#' * k}{'.' * (w - k)}] {done}/{total}", end="", file=sys.stderr, flush=True)
    return cb


def register(subparsers) -> None:
    p = subparsers.add_parser("export", help="export a tracking run: tidy CSV, DLTdv8, DeepLabCut, gait diagram, video")
    p.add_argument("trial", help="trial file (.h5) with at least one tracking run")
    p.add_argument("--format", required=True, choices=("tidy", "dltdv", "dlc", "gait", "video", "all"))
    p.add_argument("--run", default=None, help="tracking run name (default: the latest)")
    p.add_argument("-o", "--output", default=None, help="output directory (default: <trial>_export)")
    p.add_argument("--frames", default=None, help="START:STOP frame range (gait, video)")
    p.add_argument("--camera", default="montage", help="video: 'montage' (2x2) or a camera name / number")
    p.add_argument("--scale", type=float, default=None, help="video: image scale (default 0.5 montage, 1 single)")
    p.add_argument("--fps", type=float, default=25.0, help="video: playback frame rate (default 25)")
    p.add_argument("--force", action="store_true", help="write into an output directory that already has files")
    p.set_defaults(func=_run)
