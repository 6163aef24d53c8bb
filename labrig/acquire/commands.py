"""CLI sub-commands of labrig.acquire: ``labrig record`` (registered by labrig.cli).

``labrig record --config rig.toml --subject S --session X --trial T --frames 1000``
opens the rig of the config (the simulated rig when no config is given or the
config has no hardware), records one trial with a progress bar on stderr, and
prints the trial summary. Exit code 0 for a complete trial, 1 for a trial that
ended early (its file is kept, marked incomplete with the reason).
"""
from __future__ import annotations

import datetime as _dt
import sys
import threading


def register(subparsers) -> None:
    """Add this area's sub-commands to the labrig parser."""
    p = subparsers.add_parser("record", help="record one synchronized trial (simulated rig when no hardware)",
                              description="Arm every camera, emit exactly N triggerbox pulses, save the "
                                          "debayered frames into one HDF5 trial file, print the summary.")
    p.add_argument("--config", "-c", default=None, help="rig.toml (default: the built-in simulated rig)")
    p.add_argument("--subject", "-s", required=True, help="animal / subject id")
    p.add_argument("--session", default=None, help="session name (default: today's date)")
    p.add_argument("--trial", "-t", required=True, help="trial name, unique within the session")
    p.add_argument("--frames", "-n", type=int, default=1000, help="number of pulses = frames per camera")
    p.add_argument("--rate", type=float, default=None, help="pulse rate in Hz (default: the config's)")
    p.add_argument("--data-dir", default=None, help="override the config's data_dir")
    p.add_argument("--operator", default=None)
    p.add_argument("--note", default="")
    p.add_argument("--raw", action="store_true", help="also store the raw Bayer frames")
    p.add_argument("--save-mode", choices=("auto", "stream", "after"), default="auto",
                   help="debayer+write during the trial, after it, or decide from the data rate")
    p.add_argument("--prerender", type=int, default=None,
                   help="sim cameras: render this many frames before the trial and replay them")
    p.set_defaults(func=run_record)


class ProgressBar:
    """A one-line text progress bar; the stream is looked up when the bar is made
    (not when this module is imported), so a redirected sys.stderr is honoured."""

    def __init__(self, stream=None, width: int = 30):
        self.stream = stream if stream is not None else sys.stderr
        self.width, self.last = width, None

    def __call__(self, p) -> None:
        filled = int(self.width * p.done / max(1, p.total))
        line = f"\r{p.phase:8s} [{'#' * filled}{'.' * (self.width - filled)}] {p.done}/{p.total}"
        if line != self.last:
            if self.last is not None and not self.last.startswith(f"\r{p.phase:8s}"):
                self.stream.write("\n")
            self.stream.write(line)
            self.stream.flush()
            self.last = line

    def done(self) -> None:
        if self.last is not None:
            self.stream.write("\n")
            self.stream.flush()


def run_record(args) -> int:
    from labrig.acquire.rig import open_rig
    from labrig.config import load_config
    from labrig.errors import ConfigError
    from labrig.store.trial import TrialMeta

    cfg = load_config(args.config)
    updates = {}
    if args.data_dir:
        updates["data_dir"] = args.data_dir
    if args.raw:
        updates["store_raw"] = True
    if updates:
        cfg = cfg.model_copy(update=updates)
    if args.frames <= 0:
        raise ConfigError(f"--frames must be a positive integer, got {args.frames}")
    session = args.session or _dt.date.today().isoformat()
    meta = TrialMeta(args.subject, session, args.trial, cfg.rig_name,
                     operator=args.operator if args.operator is not None else cfg.operator, note=args.note)
    where = "simulated rig" if cfg.is_simulated else f"rig {cfg.rig_name}"
    print(f"recording {args.frames} frames from {len(cfg.cameras)} cameras on the {where}", file=sys.stderr)
    bar = ProgressBar()
    with open_rig(cfg, prerender=args.prerender) as rig:
        summary = rig.recorder(save_mode=args.save_mode).record(
            meta, args.frames, rate_hz=args.rate, progress=bar, cancel=threading.Event())
    bar.done()
    print(summary.format())
    return 0 if summary.complete else 1
