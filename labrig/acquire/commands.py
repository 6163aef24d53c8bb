"""CLI sub-commands of labrig.acquire: ``labrig record`` (registered by labrig.cli).

``labrig record --config rig.toml --subject S --session X --trial T --frames 1000``
opens the rig of the config (the simulated rig when no config is given or the
config has no hardware), records one trial with a progress bar on stderr, and
prints the trial summary. Exit code 0 for a complete trial, 1 for a trial that
ended early (its file is kept, marked incomplete with the reason).
"""
from __future__ import annotations

import datetime as _dt
import logging
import signal
import sys
import threading

from labrig.progress import PhasedProgress, Progress

logger = logging.getLogger(__name__)


def register(subparsers) -> None:
    """Add this area's sub-commands to the labrig parser."""
    p = subparsers.add_parser("record", help="record one synchronized trial (simulated rig when no hardware)",
                              description="Arm every camera, emit exactly N triggerbox pulses, write the raw "
                                          "frames into one HDF5 trial file while they are captured, debayer "
                                          "them into RGB, print the summary. SIGINT, SIGTERM and SIGHUP end "
                                          "the trial like Ctrl-C; a second one during saving leaves a "
                                          "resumable file. Unfinished trials of the data directory are "
                                          "finished first.")
    p.add_argument("--config", "-c", default=None, help="rig.toml (default: the built-in simulated rig)")
    p.add_argument("--subject", "-s", default=None, help="animal / subject id (required to record)")
    p.add_argument("--session", default=None, help="session name (default: today's date)")
    p.add_argument("--trial", "-t", default=None, help="trial name, unique within the session (required to record)")
    p.add_argument("--frames", "-n", type=int, default=1000, help="number of pulses = frames per camera")
    p.add_argument("--rate", type=float, default=None, help="pulse rate in Hz (default: the config's)")
    p.add_argument("--data-dir", default=None, help="override the config's data_dir")
    p.add_argument("--operator", default=None)
    p.add_argument("--note", default="")
    p.add_argument("--raw", action="store_true", help="also keep the raw Bayer frames")
    p.add_argument("--save-mode", choices=("auto", "stream", "after"), default="auto",
                   help="debayer during the trial, after it, or decide from the data rate")
    p.add_argument("--prerender", type=int, default=None,
                   help="sim cameras: render this many frames before the trial and replay them")
    p.add_argument("--resume-save", metavar="TRIAL", default=None,
                   help="finish an unfinished trial file (.partial): debayer what is left, then exit")
    p.add_argument("--no-resume", action="store_true",
                   help="do not finish the data directory's unfinished trials before recording")
    p.set_defaults(func=run_record)


class Stop(threading.Event):
    """A cancel event that remembers why it was set (the signal)."""
    reason = ""


_SIGNALS = {"SIGINT": "interrupted (Ctrl-C / SIGINT)", "SIGTERM": "terminated (SIGTERM)",
            "SIGHUP": "terminal closed (SIGHUP)"}


def install_signal_handlers(stop: Stop) -> dict:
    """SIGINT, SIGTERM and SIGHUP set *stop* (with the reason) instead of killing the process."""
    old = {}

    def handler(signum, frame):
        stop.reason = _SIGNALS.get(signal.Signals(signum).name, f"signal {signum}")
        stop.set()
    for name in _SIGNALS:
        sig = getattr(signal, name, None)
        if sig is not None:
            old[sig] = signal.signal(sig, handler)
    return old


def restore_signal_handlers(old: dict) -> None:
    for sig, h in old.items():
        signal.signal(sig, h)


def _say(text: str, stream=None) -> None:
    """Print, unless the terminal is gone (then the text is only logged)."""
    logger.info(text)
    try:
        print(text, file=stream or sys.stdout, flush=True)
    except (OSError, ValueError):
        pass


def _resume(path, stop) -> int:
    from labrig.acquire.saving import resume_save
    bar = Progress("resume")
    try:
        r = resume_save(path, progress=bar, cancel=stop)
    finally:
        bar.close()
    _say(r.format())
    return 0 if r.complete else 1


def _check_args(args) -> None:
    from labrig.errors import ConfigError
    from labrig.store.trial import has_control
    if args.frames <= 0:
        raise ConfigError(f"--frames must be a positive integer, got {args.frames}")
    if args.prerender is not None and args.prerender <= 0:
        raise ConfigError(f"--prerender must be a positive number of frames, got {args.prerender}")
    if args.session is not None and not args.session.strip():
        raise ConfigError("--session is empty: give a session name or leave it out (today's date)")
    for what in ("operator", "note", "subject", "session", "trial"):
        v = getattr(args, what)
        if v is not None and has_control(v):
            raise ConfigError(f"--{what} contains control characters (terminal escape codes): {v!r}")


def _config_for(args):
    from labrig.config import load_config, parse_config
    cfg = load_config(args.config)
    updates = {}
    if args.data_dir:
        updates["data_dir"] = args.data_dir
    if args.raw:
        updates["store_raw"] = True
    if args.rate is not None:
        updates["triggerbox"] = {**cfg.triggerbox.model_dump(mode="json"), "rate_hz": args.rate}
    if updates:   # validated like the file, so `--rate 1` is a clear error, not a traceback
        src = "command line" + (f" with {args.config}" if args.config else "")
        cfg = parse_config({**cfg.model_dump(mode="json"), **updates}, src)
    return cfg


def run_record(args) -> int:
    from labrig.acquire.rig import open_rig
    from labrig.acquire.service import finish_unfinished
    from labrig.errors import ConfigError
    from labrig.store.trial import TrialMeta

    stop = Stop()
    old = install_signal_handlers(stop)
    try:
        if args.resume_save:
            return _resume(args.resume_save, stop)
        if not args.subject or not args.trial:
            raise ConfigError("record needs --subject and --trial (or --resume-save TRIAL)")
        _check_args(args)
        cfg = _config_for(args)
        session = args.session if args.session is not None else _dt.date.today().isoformat()
        meta = TrialMeta(args.subject, session, args.trial, cfg.rig_name,
                         operator=args.operator if args.operator is not None else cfg.operator, note=args.note)
        if not args.no_resume:
            finish_unfinished(cfg.data_dir, cancel=stop, say=lambda line: _say(line, sys.stderr))
        if stop.is_set():
            raise ConfigError(f"{stop.reason} before the trial started: nothing recorded")
        where = "simulated rig" if cfg.is_simulated else f"rig {cfg.rig_name}"
        _say(f"recording {args.frames} frames from {len(cfg.cameras)} cameras on the {where}", sys.stderr)
        bar = PhasedProgress(enabled=not getattr(args, "quiet", False))
        # the CLI injects the simulator (the core does not import it); imported here, not at
        # the top: building the `labrig` parser must not import the simulator and OpenCV
        from labrig.sim.backend import needs_scene, scene_for_config
        sim_source = scene_for_config(cfg) if needs_scene(cfg) else None
        try:
            with open_rig(cfg, sim_source=sim_source, prerender=args.prerender) as rig:
                summary = rig.recorder(save_mode=args.save_mode).record(
                    meta, args.frames, progress=bar, cancel=stop)
        finally:
            bar.close()
        _say(summary.format())
        return 0 if summary.complete else 1
    finally:
        restore_signal_handlers(old)
