"""Command-line entry point: argument parsing only; every command calls into the core.

Each area registers its own sub-commands from ``labrig/<area>/commands.py``
(function ``register(subparsers)``; each parser sets ``func(args) -> int``).
Errors of the LabrigError family are printed as one clear line, exit code 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from labrig import __version__
from labrig.errors import LabrigError

COMMAND_MODULES = (
    "labrig.commands",            # config, info, ls, import, export, demo
    "labrig.sim.commands",        # sim
    "labrig.triggerbox.commands", # triggerbox
    "labrig.acquire.commands",    # record
    "labrig.doctor.commands",     # doctor
    "labrig.calibrate.commands",  # calibrate
    "labrig.track.commands",      # track
    "labrig.export.commands",     # export (tidy, dltdv, dlc, gait, video)
    "labrig.tui.commands",        # tui (imports textual lazily)
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="labrig",
        description="Record, calibrate and track rodent treadmill trials (simulated rig when no hardware is configured).")
    parser.add_argument("--version", action="version", version=f"labrig {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        return int(args.func(args) or 0)
    except LabrigError as exc:
        print(f"labrig: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("labrig: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `labrig ls | head`: the reader went away; not an error of ours.
        import os
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
