"""Which trials are tracked and where their init files are: light (h5py, no tracker), so that
`labrig ls`, the lab store's status and the Track screen's list do not import the tracker (scipy, numba):
``labrig ls`` of 300 trials spent 11 s of its 16 s importing it."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from labrig.conventions import init_path
from labrig.errors import ConfigError, LabrigError
from labrig.store.trial import list_tracking_runs, read_tracking_run
from labrig.track.batch_args import DEFAULT_INIT_PATTERN


def tracked_run(path: str | Path) -> str | None:
    """Name of the latest readable tracking run of a trial, None when it has none."""
    for name in reversed(list_tracking_runs(path)):
        try:
            read_tracking_run(path, name)
        except (LabrigError, OSError, KeyError, ValueError, TypeError):
            continue                      # a run cut short while being written: not a run
        return name
    return None


def init_finder(init_for=None, pattern: str = DEFAULT_INIT_PATTERN) -> Callable[[Path], Path | None]:
    """A function trial -> init CSV (or None).

    ``init_for``: a callable (returned as is), one CSV path used for every
    trial, or None: ``pattern`` (``{stem}`` = trial file name without .h5)
    beside the trial, else ``init.csv`` in the trial's directory.
    """
    if callable(init_for):
        return init_for
    if init_for is not None:
        one = Path(init_for)
        if not one.is_file():
            raise ConfigError(f"init file {one} does not exist")
        return lambda trial: one
    if "{stem}" not in pattern:
        raise ConfigError(f"init pattern {pattern!r} must contain {{stem}}")

    def find(trial: Path) -> Path | None:
        for cand in (init_path(trial, pattern), trial.with_name("init.csv")):
            if cand.is_file():
                return cand
        return None
    return find
