"""Tracking use cases shared by the CLI, the batch, the demo and the terminal UI.

Each function is one thing a user asks for: track a trial and store the run
(:func:`track_and_store`, from labrig.track.runs so the batch below can use it too),
re-track from corrections (:func:`retrack`) and
store it later (:func:`save_run`), where a trial's init file is
(:func:`init_path`), the automatic start (:func:`automatic_start`), what a run says (:func:`summarize`, :class:`RunSummary`)
and which frames deserve a look (:func:`frames_to_review`). "Track, then
write_tracking_run" lives here only.
"""
from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np

from labrig import conventions
from labrig.conventions import DEFAULT_CAMERA_SIDES, PAWS, paw_side
from labrig.errors import TrackingError
from labrig.track.init import Points, check_complete, read_points, write_points
from labrig.track.params import METHODS, TrackParams
from labrig.track.pipeline import track_trial
from labrig.track.runs import StoredRun, track_and_store
from labrig.track.source import as_source
from labrig.track.subject_prior import find_paws_of_subject
from labrig.store.tracks import STATUS, TrackingRun
from labrig.store.trial import list_tracking_runs, read_tracking_run, write_tracking_run

logger = logging.getLogger(__name__)

__all__ = ["METHODS", "RunSummary", "StoredRun", "auto_init_path", "automatic_start", "camera_sides",
           "frames_to_review", "init_path", "latest_run", "read_init", "retrack", "save_run", "summarize",
           "track_and_store", "tracking_params", "write_init"]

AUTO_INIT_PATTERN = "{stem}.auto-init.csv"
"""Where the automatic start writes the paws it is sure of, beside the trial."""

WARN_SHARE = 0.2
"""A run whose frames with a remapped, predicted or interpolated own paw exceed this share gets a warning."""

JUMP_PX = 40.0
"""A paw moving more than this many pixels between two frames is a jump worth a look."""

LOW_SCORE_PERCENTILE = 95.0
"""Frames whose worst own-paw score is above this percentile of the run's scores (higher = worse)."""


def init_path(trial: str | Path) -> Path:
    """Where a trial's initial paw positions live: ``<trial>.init.csv`` beside the trial file (the one rule,
    labrig.conventions.init_path, that the batch and the lab worker use too)."""
    return conventions.init_path(trial)


def auto_init_path(trial: str | Path) -> Path:
    """Where the automatic start writes the paws it is sure of: ``<trial>.auto-init.csv`` (never read as
    an init file by the tracker or the lab worker; a start for the user's clicks)."""
    return conventions.init_path(trial, AUTO_INIT_PATTERN)


def automatic_start(trial: str | Path, reader=None, report=None) -> tuple[Points | None, list[str]]:
    """(the four paws' init points, []) found without a click, or (None, the paws it is unsure of).

    The sure paws are written to :func:`auto_init_path` either way, so a user places only the others
    (the Review screen starts from them). ``report(text)`` is told when the subject's earlier trial lent
    its colours."""
    src = as_source(reader if reader is not None else str(trial))
    found, prior = find_paws_of_subject(trial, src)   # with the subject's learned colours if a trial has them
    if prior is not None:
        if report is not None:         # (subject_prior logs it)
            report(f"automatic start: the paw colours learned on {prior} (same subject)")
    write_points(found.as_points(), auto_init_path(trial), src.camera_names)
    if found.unsure:
        logger.info("%s: the automatic start is unsure of %s", Path(trial).name, ", ".join(found.unsure))
        return None, list(found.unsure)
    return found.as_points(), []


def read_init(path: str | Path, reader) -> dict:
    """The trial's initial paw positions {(frame, cam, paw): (x, y)}: its init file, else the sure paws of
    its automatic start ({} when it has neither)."""
    ip = init_path(path)
    if not ip.exists():
        ip = auto_init_path(path)
    if not ip.exists():
        return {}
    pts = read_points(str(ip), reader.camera_names, [c.side for c in reader.cameras],
                      (reader.cameras[0].width, reader.cameras[0].height), reader.n_frames)
    return dict(pts.rows)


def write_init(path: str | Path, points: dict, reader) -> Path:
    """Check that every camera has both paws of its side placed, then write the init file; its path."""
    pts = Points(dict(points))
    first = min((f for f, _, _ in points), default=0)
    check_complete(pts, first, [c.side for c in reader.cameras])
    out = init_path(path)
    write_points(pts, out, reader.camera_names)
    return out


def tracking_params(config) -> TrackParams:
    """The tracker parameters of a rig config's ``[tracking]`` table."""
    return TrackParams.from_config(config.tracking)


def latest_run(path: str | Path) -> StoredRun | None:
    """The trial's newest tracking run, or None when it has none."""
    names = list_tracking_runs(path)
    return StoredRun(names[-1], read_tracking_run(path, names[-1])) if names else None


def retrack(path: str | Path, run: TrackingRun, corrections: dict, *, parent: str = "",
            progress=None, cancel=None) -> TrackingRun:
    """Re-track ``run`` forward from its first correction ({(frame, cam, paw): (x, y)}); nothing is written."""
    if not corrections:
        raise TrackingError("re-tracking needs at least one correction")
    init = init_path(path)
    names = set(TrackParams().to_dict())
    params = {k: v for k, v in (run.params or {}).items() if k in names}
    start = min(f for f, _, _ in corrections)
    new = track_trial(str(path), str(init) if init.exists() else None, params=params,
                      corrections=Points(dict(corrections)), from_run=run, from_frame=start,
                      method=run.method or "full", progress=progress, cancel=cancel)
    new.parent = parent or None
    new.note = (new.note + "; " if new.note else "") + f"corrected at {len(corrections)} position(s)"
    return new


def save_run(path: str | Path, run: TrackingRun) -> str:
    """Store a run (e.g. a re-track) as the trial's next tracking run; its name."""
    return write_tracking_run(path, run)


def camera_sides(config, run: TrackingRun) -> list[str]:
    """The side of each camera of ``run``, from the rig config (by name), else labrig's default order."""
    by_name = {c.name: c.side for c in config.cameras} if config is not None else {}
    names = run.camera_names or [c.name for c in config.cameras][:run.n_cameras]
    return [by_name.get(n, DEFAULT_CAMERA_SIDES[i % len(DEFAULT_CAMERA_SIDES)]) for i, n in enumerate(names)]


def _own(sides) -> np.ndarray:
    return np.array([[paw_side(p) == s for p in PAWS] for s in sides])          # (C, P)


def tracked_range(run: TrackingRun) -> tuple[int, int]:
    """[first, end) of the frames the run actually tracked (a cancelled run stops early)."""
    fr = (run.params or {}).get("frames_tracked")
    end = run.n_frames
    if fr and len(fr) == 2:
        end = min(run.n_frames, int(fr[1]))
    first = int((run.params or {}).get("first_frame", 0) or 0)
    return min(first, end), end


@dataclasses.dataclass
class RunSummary:
    """What a run says: frames tracked, frames with an own paw in each status, collisions, warnings."""
    n_frames: int
    tracked: tuple[int, int]
    frames_with: dict[str, int]
    collisions: int
    to_review: int
    runtime_s: float
    note: str = ""
    warnings: list[str] = dataclasses.field(default_factory=list)

    @property
    def n_tracked(self) -> int:
        return self.tracked[1] - self.tracked[0]

    def line(self) -> str:
        """One line: tracked frames, counts by status, frames to look at, runtime."""
        counts = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in self.frames_with.items()
                           if v or k == "lost")
        head = (f"{self.n_tracked} of {self.n_frames} frames tracked" if self.n_tracked < self.n_frames
                else f"{self.n_frames} frames")
        text = (f"{head} · frames with a paw {counts} · collisions resolved {self.collisions} · "
                f"{self.to_review} to look at (n on Review) · {self.runtime_s:.1f} s")
        return text + (f" · {self.note}" if self.note else "")

    def format(self) -> str:
        return "\n".join([self.line()] + [f"WARNING: {w}" for w in self.warnings])


def summarize(run: TrackingRun, sides, warn_share: float = WARN_SHARE) -> RunSummary:
    """Summary of ``run`` over the frames it tracked, counting a frame once per status of its own paws."""
    first, end = tracked_range(run)
    own = _own(sides)[None]
    st = run.status[first:end]
    frames_with = {}
    for name in ("detected", "corrected", "predicted", "interpolated", "remapped", "lost", "missing_frame"):
        frames_with[name] = int(((st == STATUS[name]) & own).any(axis=(1, 2)).sum())
    kinds = [e.get("kind", "") for e in run.events]
    collisions = sum(k in ("collision_II_end", "collision_III", "swap") for k in kinds)
    n = max(end - first, 1)
    warnings = [f"{frames_with[k]} of {end - first} frames ({100 * frames_with[k] / n:.0f}%) have a {k} paw "
                f"(over {100 * warn_share:.0f}%): check them on Review (n)"
                for k in ("remapped", "predicted", "interpolated", "lost") if frames_with[k] > warn_share * n]
    if end < run.n_frames:
        warnings.append(f"frames {end}-{run.n_frames - 1} were not tracked ({run.note or 'stopped early'})")
    review = sum(len(frames_to_review(run, c, [p for p in range(len(PAWS)) if own[0, c, p]]))
                 for c in range(run.n_cameras))
    return RunSummary(run.n_frames, (first, end), frames_with, collisions, review, run.runtime_s, run.note,
                      warnings)


def frames_to_review(run: TrackingRun, cam: int, paws, jump_px: float = JUMP_PX,
                     percentile: float = LOW_SCORE_PERCENTILE) -> np.ndarray:
    """Sorted frames of camera ``cam`` needing a look: a paw of ``paws`` lost, remapped, predicted,
    scored worst, or jumping more than ``jump_px`` from the frame before (tracked frames only)."""
    first, end = tracked_range(run)
    paws = list(paws)
    st = run.status[first:end, cam][:, paws]
    sc = run.score[first:end, cam][:, paws]
    bad = np.isin(st, [STATUS["lost"], STATUS["remapped"], STATUS["predicted"]]).any(axis=1)
    finite = sc[np.isfinite(sc)]
    if finite.size:
        bad |= np.nan_to_num(sc, nan=-np.inf).max(axis=1) > np.percentile(finite, percentile)
    xy = run.xy[first:end, cam][:, paws]
    if len(xy) > 1:
        step = np.hypot(*np.moveaxis(np.diff(xy, axis=0), -1, 0))               # (F-1, P)
        bad[1:] |= np.nan_to_num(step, nan=0.0).max(axis=1) > jump_px
    return np.flatnonzero(bad) + first
