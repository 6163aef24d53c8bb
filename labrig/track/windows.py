"""Where each paw is looked for at a frame (used by labrig.track.tracker.Tracker).

The tracker centres a paw's search window in each camera of its side at the projection of its
prediction (``centre``, keyed (camera, paw)); these functions move those centres, or give what the
detection is to avoid. Method full: a type II collision's spline re-centres the windows and a paw
hidden in both cameras follows its template (labrig.track.spline_guide.SplineGuide, :func:`guide_windows`);
the other side's paws are the tips the detection avoids (:func:`far_positions`). A lost paw is looked for
where it can be, not where its coasting filter drifted to (:func:`recovery_windows`).
"""
from __future__ import annotations

import numpy as np

from labrig.geometry.dlt import project
from labrig.store.tracks import TrackingRun
from labrig.track.params import TrackParams
from labrig.track.resolve import SideResolver, TrackState
from labrig.track.spline_guide import SplineGuide


def guide_windows(guide: SplineGuide, state: TrackState, params: TrackParams, method: str, templates: dict | None,
                  n: int, cams: list[int], front: int, hind: int, pred3: dict, centre: dict) -> dict[int, bool]:
    """Method full: type II collisions per camera (their splines re-centre windows), hidden paws."""
    colliding = {cam: False for cam in cams}
    if method != "full":
        return colliding
    for cam in cams:
        colliding[cam] = guide.collision(state.run, n, cam, front, hind, centre)
    if any(colliding.values()) and params.collision_direction:
        guide.expected_direction(cams, front, hind, state.filter3d, pred3, centre)
    if templates is not None and params.hidden_spline:
        for paw in (front, hind):
            guide.hidden(state.run, n, cams, paw, state.coasting[paw], state.filter3d[paw], state.lateral,
                         pred3, centre, state.coasting)
    return colliding


def recovery_windows(sides: SideResolver, cams: list[int], paws: tuple[int, ...], pred3: dict, centre: dict) -> None:
    """A lost paw is looked for where it can be: at its lateral reference, on the belt, between the
    other paws' positions along the belt (not where its coasting filter has drifted to)."""
    params = sides.params
    if params.recover_widen <= 1.0 or pred3[paws[0]] is None:
        return
    front, hind = paws
    for paw in paws:
        if not sides.searching(paw) or not np.all(np.isfinite(pred3[paw])):
            continue
        at = np.array(pred3[paw], float)
        others = [pred3[q] for q in range(4) if q != paw and not sides.lost(q) and pred3[q] is not None
                  and np.all(np.isfinite(pred3[q]))]
        mate = hind if paw == front else front
        ahead = params.recover_ahead_mm
        sign = 1.0 if paw == front else -1.0
        if ahead is not None and not sides.coasting[mate] and np.all(np.isfinite(pred3[mate])) and \
                sign * (at[0] - pred3[mate][0]) <= 0.0:
            # the side's order: a front paw is ahead of its hind paw, a hind paw behind its front paw; a lost
            # paw whose prediction has drifted to the wrong side of its seen mate is searched for there
            at[0] = float(pred3[mate][0] + sign * ahead)
        elif others:
            xs = [o[0] for o in others]
            at[0] = float(np.clip(at[0], min(xs) - 40.0, max(xs) + 40.0))
        at[2] = float(np.clip(at[2], 0.0, 4.0))
        at = sides.lateral.anchored(paw, at)
        for cam in cams:
            centre[cam, paw] = project(sides.coefs[cam], at)
        if ahead is not None:
            pred3[paw] = at        # the pairs are judged against where it is searched for, not the drift


def far_positions(run: TrackingRun, n: int, paws: tuple[int, ...], pred3: dict) -> list[np.ndarray]:
    """3D of the other side's paws: this frame's where that side is done already, else the prediction."""
    pos = []
    for q in range(4):
        if q not in paws:
            x = run.xyz[n, q].astype(float)
            x = x if np.all(np.isfinite(x)) else pred3[q]
            if np.all(np.isfinite(x)):
                pos.append(x)
    return pos
