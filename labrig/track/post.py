"""After-the-fact work on a run (method full), as functions of the run: gap filling, smoothing, 3D.

Gap filling as frames arrive (labrig.track.gaps, and the 3D of the filled
frames), and at the end of a run the last gaps, each filled gap redrawn to
the third detection after it (the paw emerging partly seen,
labrig.track.gaps.redraw_emerging), and the smoothing of the 2D
tracks (labrig.track.smooth) with their 3D, residuals and reprojection errors
recomputed. Tracking is offline: a curve that knows where the paw reappeared,
or the frames after a detection, is a better estimate than the prediction.
Nothing here keeps state; the caller passes the run and the calibration.
"""
from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from labrig.conventions import PAWS, paw_is_front
from labrig.geometry.dlt import project
from labrig.track.collisions import xyz_from_views
from labrig.track.gaps import fill_gap, redraw_emerging
from labrig.track.params import TrackParams
from labrig.track.smooth import smooth_tracks
from labrig.store.tracks import STATUS as S
from labrig.store.tracks import TrackingRun


def gap_kinds(params: TrackParams) -> tuple[int, ...]:
    """The status codes a fillable gap consists of."""
    return (S["predicted"], S["remapped"]) if params.fill_remapped else (S["predicted"],)


def fill_gaps(run: TrackingRun, coefs: np.ndarray, params: TrackParams, n: int, cams: list[int],
              paws: Iterable[int], last: bool = False, kept: np.ndarray | None = None) -> None:
    """The gaps that frame n completes (``last``: also those it ends itself), for one side, and their 3D;
    ``kept`` (F, C, P) bool: points not to fill (labrig.track.gaps.fill_gap)."""
    if params.fill_gap_frames <= 0:
        return
    kinds = gap_kinds(params)
    for paw in paws:
        filled: set[int] = set()
        for cam in cams:
            filled.update(fill_gap(run.xy, run.status, n, cam, paw, params.fill_gap_frames, kinds, last=last,
                                    kept=kept))
        reconstruct_frames(run, coefs, sorted(filled), cams, paw)


def finish_run(run: TrackingRun, coefs: np.ndarray, params: TrackParams, sides: dict[str, tuple[list[int], list[int]]],
               n: int, start: int, kept: np.ndarray | None = None) -> None:
    """After the last tracked frame n: the last gaps, the gaps redrawn past the paw's emerging, then
    smoothing of frames from ``start`` on, then the 3D, residual and reprojection errors of the frames
    redrawn or smoothed (once per frame, from its final 2D points).

    ``sides``: {side: (its two cameras, its two paws)}; ``kept``: points the gaps leave as they are
    (:func:`fill_gaps`).
    """
    for cams, paws in sides.values():                  # no frame after n: the gaps n itself ends
        fill_gaps(run, coefs, params, n, cams, paws, last=True, kept=kept)
    todo: list[tuple[list[int], int, set[int]]] = [(cams, paw, set()) for cams, paws in sides.values()
                                                   for paw in paws]      # each paw's frames to refresh
    if params.fill_gap_frames > 0 and params.fill_emerging > 0:
        for cams, paw, frames in todo:
            if paw_is_front(PAWS[paw]):                # only a front paw comes out partly seen (redraw_side)
                frames.update(redraw_side(run, cams, paw, start, params.fill_emerging))
    if params.smooth_window >= 3:
        keep = None if params.smooth_keep_px is None else tuple(params.smooth_keep_px)
        changed = smooth_tracks(run.xy, run.status, params.smooth_window, start=start, keep=keep)
        for cams, paw, frames in todo:
            frames.update(np.flatnonzero(changed[:, cams, paw].any(axis=1)).tolist())
    for cams, paw, frames in todo:                     # each frame's 3D once, from its final 2D points
        refresh_frames(run, coefs, sorted(frames), cams, paw)


def redraw_side(run: TrackingRun, cams: list[int], paw: int, start: int, skip: int) -> list[int]:
    """Each filled gap of the paw in its cameras redrawn to the detection ``skip`` + 1 after it; the frames
    redrawn, their residual and the redrawn cameras' reprojection errors cleared (a redrawn detection is no
    longer a camera's own). Their 3D is the caller's to refresh (:func:`finish_run`: once, after smoothing).

    :func:`finish_run` redraws the front paws only: a front paw hides behind the chest at swing onset and
    comes out from under the body edge partly seen (labrig.track.gaps); a hind paw, not tucked under the
    body, reappears whole. Traced on the 9 tuning families x seeds 1-2 (200 frames): all 8 hind-paw gaps
    redrawn got worse (their frames' error, clipped at 50 px, 463 -> 751 px in sum), e.g.
    agouti-green-gallop s1, left hind paw, cameras 2-3, frames 81-86 (a flick while hidden in both
    cameras): detections at 85-86 0.1-7 px off the tip moved 18-20 px, the fill from 34-47 to 50-71 px off."""
    frames: set[int] = set()
    for cam in cams:
        redrawn = redraw_emerging(run.xy, run.status, cam, paw, start, skip)
        run.reproj[redrawn, paw, cam] = np.nan
        frames.update(redrawn)
    order = sorted(frames)
    run.residual[order, paw] = np.nan
    return order


def refresh_frames(run: TrackingRun, coefs: np.ndarray, frames: Iterable[int], cams: list[int], paw: int) -> None:
    """The paw's 3D at frames whose 2D points changed, then their DLT residual and reprojection errors."""
    frames = list(frames)
    reconstruct_frames(run, coefs, frames, cams, paw)
    for f in frames:
        frame_errors(run, coefs, f, cams, paw)


def reconstruct_frames(run: TrackingRun, coefs: np.ndarray, frames: Iterable[int], cams: list[int],
                       paw: int) -> None:
    """3D of the paw at frames where both cameras have a seen or interpolated point."""
    ok = (S["detected"], S["corrected"], S["interpolated"])
    for f in frames:
        if all(run.status[f, cam, paw] in ok for cam in cams):
            xyz = xyz_from_views(coefs, cams, list(run.xy[f, cams, paw].astype(float)), None)
            if np.all(np.isfinite(xyz)):
                run.xyz[f, paw] = xyz


def frame_errors(run: TrackingRun, coefs: np.ndarray, n: int, cams: list[int], paw: int) -> None:
    """DLT residual and per-camera reprojection error of the paw at frame n (from run.xyz and run.xy)."""
    xyz = run.xyz[n, paw].astype(float)
    if not np.all(np.isfinite(xyz)):
        return
    own = [cam for cam in cams if run.status[n, cam, paw] in (S["detected"], S["corrected"])]
    if own:
        e = np.linalg.norm(project(coefs[own], xyz) - run.xy[n, own, paw], axis=-1)
        run.reproj[n, paw, own] = e
        if len(own) >= 2:
            run.residual[n, paw] = np.sqrt(np.sum(e ** 2) / (2 * len(own) - 3))
