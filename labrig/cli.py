"""Command-line entry point: argument parsing only; every command calls into the core.

Each area registers its own sub-commands from ``labrig/<area>/commands.py``
(function ``register(subparsers)``; each parser sets ``func(args) -> int``).

Exit codes (the one table; README "Exit codes"):

====  ==========================================================================
0     success
1     a data or device error (a LabrigError other than ConfigError: a corrupt or
      missing trial, a failed calibration, a device that does not answer, ...),
      or a command that ran but reports failures (e.g. a batch with failed trials)
2     a usage error: bad arguments (argparse) or an invalid option / rig config
      (ConfigError)
130   interrupted (Ctrl-C)
====  ==========================================================================

Every command takes ``-q`` (no progress, errors only), ``-v`` / ``-vv`` (more
log output) and ``--log-file F`` (append the log to F), before or after the
command name. Errors are printed as one line naming the problem; an
unexpected exception (a bug) is logged with its traceback and exits 1.
"""
from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys

from labrig import __version__
from labrig.errors import ConfigError, LabrigError
from labrig.logs import configure_logging
from labrig.progress import PROGRESS_MARK

logger = logging.getLogger("labrig.cli")   # not __name__: it is "__main__" under python -m labrig.cli

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130

COMMAND_MODULES = (
    "labrig.commands",            # config, info, ls, import, demo
    "labrig.sim.commands",        # sim
    "labrig.triggerbox.commands", # triggerbox
    "labrig.acquire.commands",    # record
    "labrig.doctor.commands",     # doctor
    "labrig.calibrate.commands",  # calibrate
    "labrig.track.commands",      # track
    "labrig.service.commands",    # worker (the lab service)
    "labrig.export.commands",     # export (tidy, dltdv, dlc, gait, overlay, video, nwb, sleap)
    "labrig.tui.commands",        # tui (imports textual lazily)
)


def add_common_options(parser: argparse.ArgumentParser, suppress: bool) -> None:
    """-q / -v / --log-file on *parser* (SUPPRESS defaults on sub-commands keep the top level's)."""
    have = parser._option_string_actions   # noqa: SLF001 (argparse has no public lookup)
    d = (lambda v: argparse.SUPPRESS) if suppress else (lambda v: v)
    g = parser.add_argument_group("output and logging")
    if "-q" not in have and "--quiet" not in have:
        g.add_argument("-q", "--quiet", action="store_true", default=d(False),
                       help="no progress output; only errors on the console")
    if "-v" not in have and "--verbose" not in have:
        g.add_argument("-v", "--verbose", action="count", default=d(0),
                       help="more log output on the console (-vv: debug)")
    if "--log-file" not in have:
        g.add_argument("--log-file", default=d(None), metavar="FILE",
                       help="append the log (INFO and above, -vv: DEBUG) with timestamps to FILE")


def _all_subparsers(parser: argparse.ArgumentParser):
    for action in parser._actions:   # noqa: SLF001
        if isinstance(action, argparse._SubParsersAction):   # noqa: SLF001
            for sp in dict.fromkeys(action.choices.values()):
                yield sp
                yield from _all_subparsers(sp)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="labrig",
        description="Record, calibrate and track rodent treadmill trials (simulated rig when no hardware is configured).",
        epilog="exit codes: 0 ok, 1 data or device error, 2 usage error, 130 interrupted")
    parser.add_argument("--version", action="version", version=f"labrig {__version__}")
    add_common_options(parser, suppress=False)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    for sp in _all_subparsers(parser):
        add_common_options(sp, suppress=True)
    return parser


def exit_code(exc: BaseException) -> int:
    """The exit code for an exception that ended a command (see the module's table)."""
    if isinstance(exc, KeyboardInterrupt):
        return EXIT_INTERRUPTED
    if isinstance(exc, ConfigError):
        return EXIT_USAGE
    return EXIT_ERROR


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        undo = configure_logging(int(args.verbose or 0), bool(args.quiet), args.log_file)
    except ConfigError as exc:
        print(f"labrig: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    logger.info("labrig %s: %s", __version__, " ".join(sys.argv[1:] if argv is None else argv))
    try:
        rc = int(args.func(args) or 0)
        logger.info("exit %d", rc)
        return rc
    except LabrigError as exc:
        print(f"labrig: error: {exc}", file=sys.stderr)
        logger.debug("error details", exc_info=True)
        logger.info("exit %d: %s: %s", exit_code(exc), type(exc).__name__, exc,
                    extra={PROGRESS_MARK: True})   # in the log file, not again on the console
        return exit_code(exc)
    except KeyboardInterrupt:
        print("labrig: interrupted", file=sys.stderr)
        logger.info("exit 130: interrupted", extra={PROGRESS_MARK: True})
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # `labrig ls | head`: the reader went away; not an error of ours.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_OK
    except Exception:   # a bug: keep the traceback (console and log file), exit 1
        logger.critical("unexpected error (a bug in labrig; please report it with this traceback)",
                        exc_info=True)
        return EXIT_ERROR
    finally:
        undo()


if __name__ == "__main__":
    sys.exit(main())
