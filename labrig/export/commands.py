"""CLI: ``labrig export TRIAL.h5 --format FORMAT [--run NAME] -o DIR`` (FORMAT: see api.FORMATS, or all)."""
from __future__ import annotations

import logging
from pathlib import Path

from labrig.errors import ConfigError
from labrig.progress import progress_for

logger = logging.getLogger(__name__)

# Same tuples as labrig.export.api (kept here so building the parser imports nothing heavy).
FORMATS = ("tidy", "dltdv", "dlc", "gait", "overlay", "video", "sleap", "nwb")
WHOLE_TRIAL = ("tidy", "dltdv", "dlc", "video", "sleap", "nwb")
CODECS = ("h264", "h264-444", "ffv1", "mjpeg")
OPTIONAL = {"nwb": ("pynwb", "ndx_pose"), "sleap": ("sleap_io",), "video": ("av",)}
"""Formats whose packages are extras; ``--format all`` skips them (with a warning) when missing."""


def _frames(text: str | None) -> slice | None:
    if not text:
        return None
    try:
        a, _, b = text.partition(":")
        return slice(int(a) if a else None, int(b) if b else None)
    except ValueError:
        raise ConfigError(f"--frames must look like START:STOP (e.g. 0:200), got {text!r}") from None


def _missing_packages(fmt: str) -> list[str]:
    import importlib.util
    need = OPTIONAL.get(fmt, ()) + (OPTIONAL["video"] if fmt in ("sleap", "nwb") else ())
    return [m for m in need if importlib.util.find_spec(m) is None]


def _run(args) -> int:
    from labrig.export.api import export_trial
    formats = list(FORMATS) if args.format == "all" else [args.format]
    if args.frames and args.format in WHOLE_TRIAL:
        raise ConfigError(f"--frames applies to gait and overlay only; {args.format} always holds every "
                          "frame (row / video frame = frame number)")
    trial = Path(args.trial)
    out = Path(args.output) if args.output else trial.parent / f"{trial.stem}_export"
    if out.is_dir() and any(out.iterdir()) and not args.force:
        raise ConfigError(f"output directory {out} already has files; labrig does not overwrite outputs: "
                          "choose another -o or use --force")
    for fmt in formats:
        if args.format == "all" and _missing_packages(fmt):
            logger.warning("skipping %s: needs %s (pip install 'labrig[%s]')", fmt,
                           ", ".join(_missing_packages(fmt)), "nwb" if fmt == "nwb" else fmt)
            continue
        extra: dict = {"frames": _frames(args.frames) if fmt in ("gait", "overlay") else None}
        progress = progress_for(args, fmt)
        if fmt == "overlay":
            extra.update(camera=args.camera, scale=args.scale, fps=args.fps, progress=progress)
        if fmt in ("video", "sleap", "nwb"):
            extra.update(codec=args.codec, progress=progress)
        if fmt == "nwb":
            extra["nwb"] = {"species": args.species, "sex": args.sex, "age": args.age,
                            "subject_description": args.subject_description, "lab": args.lab,
                            "institution": args.institution, "experimenter": args.experimenter}
        try:
            paths = export_trial(args.trial, fmt, out, run=args.run, **extra)
        finally:
            progress.close()
        for p in paths:
            print(p)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("export", help="export a tracking run: tidy CSV, DLTdv8, DeepLabCut, gait, overlay, "
                                             "plain videos, SLEAP, NWB")
    p.add_argument("trial", help="trial file (.h5) with at least one tracking run")
    p.add_argument("--format", required=True, choices=FORMATS + ("all",),
                   help="tidy | dltdv | dlc (DeepLabCut .h5 beside the videos) | gait | overlay (marks drawn in) | "
                        "video (plain per-camera videos) | sleap (.slp) | nwb (NWB + ndx-pose) | all")
    p.add_argument("--run", default=None, help="tracking run name (default: the latest)")
    p.add_argument("-o", "--output", default=None, help="output directory (default: <trial>_export)")
    p.add_argument("--frames", default=None, help="START:STOP frame range (gait, overlay)")
    p.add_argument("--camera", default="montage", help="overlay: 'montage' (2x2) or a camera name / number")
    p.add_argument("--scale", type=float, default=None, help="overlay: image scale (default 0.5 montage, 1 single)")
    p.add_argument("--fps", type=float, default=25.0, help="overlay: playback frame rate (default 25)")
    p.add_argument("--codec", choices=CODECS, default=None,
                   help="video/sleap/nwb: plain-video codec (default h264: visually lossless .mp4; "
                        "ffv1: lossless .mkv; h264-444: 4:4:4 colour)")
    g = p.add_argument_group("NWB metadata (--format nwb; subject and session come from the trial)")
    g.add_argument("--species", default="Mus musculus", help="subject species (default Mus musculus)")
    g.add_argument("--sex", default="U", choices=("M", "F", "U", "O"), help="subject sex (default U, unknown)")
    g.add_argument("--age", default=None, help="ISO 8601 duration, e.g. P90D")
    g.add_argument("--subject-description", default=None)
    g.add_argument("--lab", default=None)
    g.add_argument("--institution", default=None)
    g.add_argument("--experimenter", default=None, help="default: the trial's operator")
    p.add_argument("--force", action="store_true", help="write into an output directory that already has files")
    p.set_defaults(func=_run)
