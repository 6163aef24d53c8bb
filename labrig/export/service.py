"""The export use case the terminal UI shares with ``labrig export``: formats by name, one call per trial.

Formats are whatever labrig.export.api offers (``FORMATS``), so a format
added there appears in every front end without a change here.
"""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Callable

from labrig.export import api

logger = logging.getLogger(__name__)

__all__ = ["default_out_dir", "export", "formats"]


def formats() -> tuple[str, ...]:
    """The export formats of this labrig, by name."""
    return tuple(api.FORMATS)


def default_out_dir(trial: str | Path) -> Path:
    """Where ``labrig export`` writes by default: ``<trial>_export`` beside the trial."""
    t = Path(trial)
    return t.parent / f"{t.stem}_export"


def export(trial: str | Path, names, out_dir: str | Path | None = None, *, run: str | None = None,
           progress: Callable[[str, int, int], None] | None = None, cancel=None) -> dict[str, list[Path]]:
    """Export tracking run ``run`` (latest when None) of ``trial`` in each format of ``names``.

    progress(format, done, total) is called as each format proceeds (frames
    for the formats that report them, else 0/1 then 1/1); ``cancel()`` True
    stops before the next format. Returns {format: files written}.
    """
    out = Path(out_dir) if out_dir is not None else default_out_dir(trial)
    written: dict[str, list[Path]] = {}
    for fmt in names:
        if cancel is not None and cancel():
            break
        if progress is not None:
            progress(fmt, 0, 1)
        cb = (lambda d, t, f=fmt: progress(f, d, t)) if progress is not None else None
        written[fmt] = list(api.export_trial(trial, fmt, out, run=run, progress=cb))
        if progress is not None:
            progress(fmt, 1, 1)
        logger.info("%s: exported %s to %s", trial, fmt, out)
    return written
