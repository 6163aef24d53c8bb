"""A previous trial of the same subject as the automatic start's prior (issue 12, part 6).

The store's layout is ``DATA/<subject>/<session>/<rig>-<trial>.h5``
(labrig.store.layout): the subject's other trials are the ``.h5`` files of
its session folders. The newest of them whose latest tracking run holds a
learned appearance (labrig.track.appearance, stored in ``run.params``) gives
the paw colour model the automatic start looks for (the same animal's paws
on the same rig), instead of the rig-wide constants.
"""
from __future__ import annotations

import logging
from pathlib import Path

from labrig.errors import LabrigError
from labrig.store.reader import list_tracking_runs, read_tracking_run
from labrig.track.appearance import Appearance

logger = logging.getLogger(__name__)

MAX_TRIALS = 10          # the newest trials looked at


def subject_trials(trial: str | Path) -> list[Path]:
    """The subject's other trial files, newest first (none when the trial is not in a store layout)."""
    path = Path(trial).resolve()
    subject_dir = path.parent.parent
    found = [p for p in subject_dir.glob("*/*.h5") if p.resolve() != path]
    return sorted(found, key=lambda p: p.stat().st_mtime, reverse=True)[:MAX_TRIALS]


def subject_appearance(trial: str | Path) -> tuple[Appearance, Path] | None:
    """The learned appearance of the newest tracked trial of the same subject, and that trial."""
    for other in subject_trials(trial):
        try:
            if not list_tracking_runs(other):
                continue
            d = read_tracking_run(other).params.get("appearance")
        except (LabrigError, OSError, KeyError, ValueError) as exc:   # an unreadable sibling is not this trial's
            logger.warning("previous trial %s not usable as a prior: %s", other, exc)
            continue
        if d:
            return Appearance.from_dict(d), other
    return None
