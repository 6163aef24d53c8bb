"""Logging set-up of the command line: where labrig's log records go.

The core only creates loggers (``logging.getLogger(__name__)``); the CLI
calls :func:`configure_logging` once per invocation:

* console (stderr): WARNING and above by default, INFO with ``-v``, DEBUG
  with ``-vv``, ERROR only with ``-q``; progress records are left out there
  (:mod:`labrig.progress` draws them itself);
* ``--log-file F``: every record from INFO (DEBUG with ``-vv``), with a
  timestamp and the logger's name, progress lines included, appended to F,
  so a night's batch leaves a log.

It returns a function that removes the handlers again (tests call the CLI
in-process many times).
"""
from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Callable

from labrig.errors import ConfigError
from labrig.progress import PROGRESS_MARK

ROOT = "labrig"
FILE_FORMAT = "%(asctime)s %(levelname)-7s %(name)s: %(message)s"


class _NoProgress(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not getattr(record, PROGRESS_MARK, False)


def console_level(verbose: int = 0, quiet: bool = False) -> int:
    if quiet:
        return logging.ERROR
    return {0: logging.WARNING, 1: logging.INFO}.get(verbose, logging.DEBUG)


def configure_logging(verbose: int = 0, quiet: bool = False, log_file: str | Path | None = None,
                      stream=None) -> Callable[[], None]:
    """Attach a console handler (and a file handler) to the ``labrig`` logger; returns the undo."""
    root = logging.getLogger(ROOT)
    handlers: list[logging.Handler] = []
    console = logging.StreamHandler(stream if stream is not None else sys.stderr)
    console.setLevel(console_level(verbose, quiet))
    console.setFormatter(logging.Formatter("labrig: %(levelname)s: %(message)s"))
    console.addFilter(_NoProgress())
    handlers.append(console)
    if log_file:
        try:
            fh = logging.FileHandler(log_file, mode="a", encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"cannot open the log file {log_file}: {exc}") from exc
        fh.setLevel(logging.DEBUG if verbose >= 2 else logging.INFO)
        fh.setFormatter(logging.Formatter(FILE_FORMAT))
        handlers.append(fh)
    old_level = root.level
    root.setLevel(min(h.level for h in handlers))
    for h in handlers:
        root.addHandler(h)

    def undo() -> None:
        for h in handlers:
            root.removeHandler(h)
            h.close()
        root.setLevel(old_level)
    return undo
