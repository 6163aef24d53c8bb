"""Track a trial and store the run: the one place "track, then write_tracking_run" is written.

Used by the tracking use cases (labrig.track.service, which the CLI, the demo
and the TUI call) and by the batch, which sits below them.
"""
from __future__ import annotations

import dataclasses
import logging
from pathlib import Path
from typing import Callable

from labrig.errors import TrackingError
from labrig.store.tracks import TrackingRun
from labrig.track.init import Points
from labrig.store.trial import open_trial, write_tracking_run
from labrig.track.pipeline import track_trial

logger = logging.getLogger(__name__)


@dataclasses.dataclass
class StoredRun:
    name: str
    run: TrackingRun


def track_and_store(path: str | Path, init, *, track: Callable = track_trial, **options) -> StoredRun:
    """Track a trial (``track(reader, init, **options)``) and store the run as its next tracking run.

    ``options`` are track_trial's (method, params, corrections, from_run,
    from_frame, progress, cancel). The trial is read through one reader,
    closed before the run is written (HDF5 allows no writer while it is
    open), and the file is written only after tracking ends, so a failure
    leaves no half-written run.
    """
    with open_trial(path) as reader:
        run = track(reader, init if init is None or isinstance(init, Points) else str(init), **options)
    if not hasattr(run, "xy") or not hasattr(run, "status"):
        raise TrackingError(f"the tracker returned {type(run).__name__}, not a TrackingRun")
    name = write_tracking_run(path, run)
    logger.info("%s: stored %s (%s, %.1f s)", path, name, run.method, run.runtime_s)
    return StoredRun(name, run)
