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
from labrig.store.reader import list_tracking_runs, open_trial, read_tracking_run
from labrig.track.appearance import Appearance
from labrig.track.autostart import FoundPaws, find_paws

logger = logging.getLogger(__name__)

MAX_TRIALS = 10          # the newest trials looked at


def _subject(path: Path) -> str | None:
    try:
        with open_trial(path) as r:
            return str(r.meta.subject)
    except (LabrigError, OSError, KeyError, ValueError, AttributeError):
        return None


def subject_trials(trial: str | Path) -> list[Path]:
    """The subject's other trial files, newest first: in the subject's folder of the store layout, and
    recorded with the same subject (none when the trial is not in a store layout)."""
    path = Path(trial).resolve()
    subject_dir = path.parent.parent
    subject = _subject(path)
    if subject is None or subject_dir.name != subject:
        return []
    found = sorted((p for p in subject_dir.glob("*/*.h5") if p.resolve() != path),
                   key=lambda p: p.stat().st_mtime, reverse=True)
    return [p for p in found[:MAX_TRIALS] if _subject(p) == subject]


def subject_appearance(trial: str | Path) -> tuple[Appearance, Path] | None:
    """The learned appearance of the newest tracked trial of the same subject, and that trial."""
    for other in subject_trials(trial):
        try:
            if not list_tracking_runs(other):
                continue
            d = read_tracking_run(other).params.get("appearance_model")
        except (LabrigError, OSError, KeyError, ValueError) as exc:   # an unreadable sibling is not this trial's
            logger.warning("previous trial %s not usable as a prior: %s", other, exc)
            continue
        if d:
            return Appearance.from_dict(d), other
    return None


def find_paws_of_subject(trial: str | Path, src) -> tuple[FoundPaws, Path | None]:
    """The automatic start on ``src`` (the trial's frames) with the subject's learned colours when a
    previous trial has them (and the rig's constants when those find more paws); the prior's trial."""
    prior = subject_appearance(trial)
    found = find_paws(src, prior=prior[0] if prior is not None else None)
    if prior is None:
        return found, None
    logger.info("%s: automatic start with the paw colours learned on %s", Path(trial).name, prior[1])
    if found.unsure:                  # the subject's colours did not suit this trial: try the rig's
        plain = find_paws(src)
        if len(plain.unsure) < len(found.unsure):
            return plain, None
    return found, prior[1]
