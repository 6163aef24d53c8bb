"""Naming every visible marker from >= 6 seeds: predict, look at the predicted size, refit.

Why this module exists: the balls of a real object may be small, white on
light-grey columns, lit from one side, in front of a busy background; a
detector that first finds every ball-like blob in the whole image and then
names them finds none of those (issue 15). Here the camera model does the
finding: the seed markers (clicked, >= 6) fit a camera; it predicts every
other marker's position and apparent size (ball diameter from the object
file, else estimated from the seeds); each prediction is searched for in a
window scaled to it (labrig.calibrate.ball_finder.find_ball: outline fit, not an
intensity centroid; where the outline is smaller than predicted, a lit cap, the
model of the lit ball of labrig.calibrate.shading; labrig.calibrate.shading_bias takes the outline's
shading bias off); the camera is refitted with what was found and the
rest is predicted again, until nothing more is added. Leave-one-out rejects found
markers the others do not support (a ball taken for its neighbour), before the seeds
are checked and at the end; through a distorting lens both use the DLT + k1 (lenscam).

Each marker ends with a status: "marked+snapped" (a seed whose ball was
found), "marked" (a seed kept where it was clicked: no ball there),
"found", or why not: "outside image", "occluded" (part of the ball hidden:
its centre cannot be trusted), "no ball found", "too far from its prediction" (a ball of
the right size was found, but farther from where the camera of the other markers puts it
than their fit allows: a neighbouring ball, an outline pulled by the column behind it),
"rejected by leave-one-out". The markers' state while they are found (uv, radius, status, whether
a lit-ball model placed the centre) is one labrig.calibrate.marker_state.Markers.
"""
from __future__ import annotations

import dataclasses
import logging

import numpy as np

from labrig.calibrate.apparent import px_per_mm, sphere_offset
from labrig.calibrate.ball_finder import as_float_rgb, ball_sizes_at, find_ball
from labrig.calibrate.lenscam import projector
from labrig.calibrate.marker_state import Markers
from labrig.calibrate.outliers import reject_unsupported
from labrig.calibrate.seedcam import pinhole_from_seeds
from labrig.calibrate.shading import fit_lit_ball
from labrig.calibrate.shading_bias import take_off_shading
from labrig.geometry.dlt import project
from labrig.geometry.fit import MIN_MARKERS, fit_dlt
from labrig.errors import CalibrationError

logger = logging.getLogger(__name__)

PINHOLE_BELOW = 12
"""Below this many known markers predictions come from a 7-parameter pinhole fit."""
RADIUS_TOL = 0.10
"""A found outline must be within 10% of the predicted radius: a partly hidden ball's
outline fit is smaller or larger (tuning scenes 10-15: at 8% 94% of whole balls pass, 2% of them
off by > 1 px; 41% of partly hidden ones are rejected; 5% rejects 9% of whole balls)."""
RADIUS_TOL_PX = 0.8
"""... or within 0.8 px: a 6-8 px ball's blurred outline is measured to +-0.5 px (at 10% tuning scenes
5 and 13 lost about half their balls, found at 0.8-0.9 of the predicted radius); from 16 px on, 10% rules."""
TOO_FAR = "too far from its prediction"
UNFOUND = ("outside image", "occluded", "no ball found", TOO_FAR, "rejected by leave-one-out")


def _size_ok(found: float, predicted: float) -> bool:
    """A found outline's radius agrees with the predicted one (RADIUS_TOL, RADIUS_TOL_PX)."""
    return abs(found - predicted) <= max(RADIUS_TOL * predicted, RADIUS_TOL_PX)


MODEL_RMS = 0.08
"""A lit-ball model fit is a ball when its misfit (grey levels RMS) is below 8% of the ball's contrast."""
MODEL_BELOW = 0.92
"""The model is tried where the outline found is smaller than 0.92 of the predicted radius (lit caps:
0.7-0.87 of it; half of all balls are a little smaller than predicted, and the model costs ~0.2 s)."""
MODEL_GROW = 1.3
"""The lit-ball model's radius may be up to 1.3x the predicted one (the prediction itself rests on outlines)."""
MODEL_MOVE = 0.12
"""The model's centre replaces the outline's when they are more than 0.12 (predicted) radius apart (a lit cap's
centre is 0.2-0.5 radius off the ball's; on evenly lit balls the two agree within ~0.05 radius)."""


def _look(img: np.ndarray, p, r: float, search: float):
    """The ball of radius about r near p: the outline fit, and where that finds an outline smaller
    than predicted, the model of the lit, blurred ball (labrig.calibrate.shading.fit_lit_ball).

    A ball lit from one side in dim light on a dark column shows a lit cap: a round outline
    smaller than the ball, with a strong edge at the terminator, off the ball's centre toward
    the light (tuning scene 1735: 0.7-0.86 of the radius, 1-2.5 px off at 7 and 12 px). At 12 px
    the radius check rejected it; at 7 px the size from the seeds was itself 0.83-0.92 of the
    ball and the caps passed, 1.6-2.5 px off. A circle of the known radius through the dim rim
    was still ~1.6 px off at 7 px; the model has the cap and the ball's dim rest, and put the
    same balls 0.02-0.3 px from their centres."""
    b = find_ball(img, p, r, search, radius_sd=0.12)
    if b.status != "ok" or b.radius >= MODEL_BELOW * r or np.linalg.norm(b.centre - p) > search + 0.5 * r:
        return b
    f = fit_lit_ball(img, p, r, span=max(search, 1.5), grow=MODEL_GROW)
    if np.linalg.norm(f.centre - b.centre) <= MODEL_MOVE * r:
        return b                                  # the model agrees with the outline
    if f.ok and f.rms <= MODEL_RMS * f.contrast:
        return dataclasses.replace(b, centre=f.centre, radius=f.radius, by_model=True)
    # a small outline the model does not explain either (low-contrast balls: tuning scene 3 at 7 px,
    # misfit 10-30% of the contrast, the model's centre 1-2.5 px off): the outline, as before; not
    # using them lost 20% of the balls of two cameras
    return b


def _camera(obj, uv, image_size):
    n = int(np.all(np.isfinite(uv), axis=1).sum())
    if n < PINHOLE_BELOW:
        return pinhole_from_seeds(obj, uv, image_size)
    return fit_dlt(obj, uv, refine=True)


MAX_DOUBT = 3
SNAP_MIN_PX, SNAP_RADII, SNAP_TOL_PX = 3.0, 0.4, 0.75
"""A seed snaps to a ball centred within max(3 px, 0.4 radius) of the click (a click is on the ball;
0.8 radius let a click snap to a neighbour or a column edge: tuning scenes 1-5, 5 seeds > 3 px off)."""


SIZE_DRIFT = 0.10
"""The size from the balls found may differ from the seeds' by this share at most."""
SIZE_AGREE = 0.12
"""Two seeds' outlines are the same size when their diameters (mm) are within 12%."""


def seed_diameter(img: np.ndarray, seeds: np.ndarray, scale: np.ndarray) -> float:
    """The ball diameter (mm) the seeds agree on, NaN when no seed shows a ball.

    Each seed offers its round outlines (labrig.calibrate.ball_finder.ball_sizes_at), in mm by the
    seeds' camera's local scale, and votes for the largest of them: a lit cap is offered inside
    its ball, never larger (the stud under a small ball is not round and seldom offered). The
    size most seeds vote for is the ball's, the largest on a tie; the median of those votes is
    the estimate. (Counting every offer instead, the caps won wherever some seeds saw only the
    cap: tuning scene 1735 at 12 and 7 px, 0.57-0.64 of the diameter; 1717 and 13 at 7 px.)"""
    votes = []
    for m in np.flatnonzero(np.all(np.isfinite(seeds), axis=1)):
        offers = [2.0 * b.radius / scale[m] for _, b in ball_sizes_at(img, seeds[m])]
        if offers:
            votes.append(max(offers))
    if not votes:
        return float("nan")
    d = np.array(votes)
    near = np.abs(np.log(d[:, None] / d[None])) <= np.log1p(SIZE_AGREE)          # (n, n)
    support = near.sum(axis=1)
    best = max(np.flatnonzero(support == support.max()), key=lambda i: d[i])
    return float(np.median(d[near[best]]))


SEED_TOL_PX = 2.0
"""A snapped seed more than this far from where the other seeds' camera puts it, and farther than
its click, is a snap to a neighbour (tuning scene 5 at 6 px, cam 2: a click 3.7 px off snapped to
the ball 5.9 px away, and the camera from it predicted the rest 5-15 px wrong)."""


def _check_seeds(obj, seeds, mk: Markers, image_size) -> None:
    """Worst first, a seed that snapped away from where the other seeds put it goes back to its click."""
    for _ in range(len(obj)):
        snapped = mk.with_status(("marked+snapped",))
        if mk.n_known() < MIN_MARKERS or not snapped:
            return
        worst, worst_err = -1, SEED_TOL_PX
        for m in snapped:
            others = mk.without(m)
            try:
                p = project(pinhole_from_seeds(obj, others, image_size), obj[m:m + 1])[0]
            except CalibrationError:
                continue
            e_snap, e_click = np.linalg.norm(mk.uv[m] - p), np.linalg.norm(seeds[m] - p)
            if e_snap > worst_err and e_snap > e_click:
                worst, worst_err = m, e_snap
        if worst < 0:
            return
        mk.set_clicked(worst, seeds[worst])


def _check_snapped(img, obj, mk: Markers, diam, image_size, which=("marked+snapped", "marked")) -> None:
    """A seed whose ball was not found at the click, or that the camera fitted on every other
    marker does not put where it snapped (a neighbouring ball, an outline pulled by the column
    behind it), is looked for again at that prediction. If no ball fits there, the seed is not
    used (status "occluded" / "no ball found", like any marker): a click is 1-3 px off where a
    found ball is ~0.1 px, and one such click was the worst error of a camera (tuning scene 3).
    which: the seed statuses checked."""
    for m in mk.with_status(which):
        others = mk.without(m)
        if np.all(np.isfinite(others), axis=1).sum() < PINHOLE_BELOW:
            return
        L = _camera(obj, others, image_size)
        proj = projector(obj, others, L)                       # with the lens's k1 where it fits better
        p = proj(obj[m])
        r = 0.5 * diam[m] * px_per_mm(L, obj[m:m + 1])[0]
        res = np.linalg.norm(proj(obj) - others, axis=1)
        spread = 1.4826 * float(np.nanmedian(res))             # how well the others fit (px)
        tol = max(SNAP_TOL_PX, 4.0 * spread)
        if mk.status[m] == "marked+snapped" and np.linalg.norm(mk.uv[m] - p) <= tol:
            continue
        b = _look(img, p, r, max(1.5, 0.3 * r))
        ball = b.status == "ok" and _size_ok(b.radius, r)
        if ball and np.linalg.norm(b.centre - p) <= tol:
            mk.set_found(m, b, "marked+snapped")
        else:
            mk.drop(m, TOO_FAR if ball else "occluded" if b.status == "occluded" else "no ball found")


def _drop_inconsistent(obj, mk: Markers, new, r_pred, image_size, doubt) -> int:
    """Set aside, worst first, the markers found this round that the camera refitted with
    everything does not put where they were found (a neighbouring ball found from a poor
    early prediction); they are tried again next round. Returns how many were dropped."""
    dropped = 0
    new = list(new)
    while new:
        L = _camera(obj, mk.uv, image_size)
        res = np.linalg.norm(project(L, obj) - mk.uv, axis=1)
        n = mk.n_known()
        tol = np.maximum(2.0, 0.3 * r_pred) if n < PINHOLE_BELOW else np.maximum(1.2, 0.2 * r_pred)
        worst = max(new, key=lambda m: res[m] / tol[m])
        if res[worst] <= tol[worst]:
            break
        mk.drop(worst, TOO_FAR)
        doubt[worst] += 1
        new.remove(worst)
        dropped += 1
    return dropped


def search_px(r: float, near: float) -> float:
    """How far (px) from its prediction a ball of radius r is looked for: half its radius, at
    least 3 px, at most half the distance to the nearest other prediction. (Session 11 measured a
    6 px cap once the DLT predicts: tuning scene 7 at 50 px cam 2 100% found instead of 94%, but
    scene 3 cam 3 87% instead of 96% and cam 2's paw volume 0.16 -> 0.23 px; not kept.)"""
    return float(np.clip(max(3.0, 0.5 * r), 0, max(1.5, 0.5 * near)))


GROW_BATCH = 3
"""Markers found between two refits of the camera. The markers nearest (on the object) to the known
ones are looked for first: a camera from 6 clicked seeds predicts its own neighbourhood to ~1 px but
the far end of the object 5-25 px off (tuning scenes 1 and 5 at 6 px), where a 3 px search takes a
neighbouring ball."""


def _predict(obj, mk: Markers, diam, d_seeds, image_size):
    """(predicted uv (M, 2), predicted radius px (M,), distance px to the nearest other prediction)
    from the camera of the known markers; updates diam from the balls found (within SIZE_DRIFT)."""
    L = _camera(obj, mk.uv, image_size)
    pred = project(L, obj)
    scale = px_per_mm(L, obj)
    if d_seeds is not None and np.isfinite(mk.radius).sum() >= MIN_MARKERS:
        # the size the finder measures on every ball found so far (shading moves an outline a
        # little), but within SIZE_DRIFT of the seeds': unbounded, the estimate ratcheted round
        # by round onto ever smaller outlines (a lit cap: tuning scene 1735, 0.97 -> 0.70)
        d = float(np.nanmedian(2.0 * mk.radius / scale))
        diam[:] = float(np.clip(d, (1 - SIZE_DRIFT) * d_seeds, (1 + SIZE_DRIFT) * d_seeds))
    others = np.linalg.norm(pred[:, None] - pred[None], axis=-1)
    others[np.eye(len(obj), dtype=bool)] = np.inf
    return pred, 0.5 * diam * scale, others.min(axis=1)


def _grow_round(img, obj, mk: Markers, diam, d_seeds, doubt, image_size) -> int:
    """One round over every marker not yet known: nearest to the known markers first, the camera
    refitted after every GROW_BATCH found; once the camera no longer needs them, clicks that did
    not snap are looked for at their prediction (a click 4.7 px off bent the camera at the far end
    of the object: tuning scene 8 at 7 px, cam 1). Returns how many were added (and kept)."""
    W, H = image_size
    todo = [m for m in range(len(obj)) if not mk.is_known(m) and doubt[m] < MAX_DOUBT]
    added = 0
    while todo:
        if "marked" in mk.status and mk.n_known() > PINHOLE_BELOW:
            _check_snapped(img, obj, mk, diam, image_size, ("marked",))
        pred, r_pred, near = _predict(obj, mk, diam, d_seeds, image_size)
        known = mk.known()
        gap = np.linalg.norm(obj[todo][:, None] - obj[known][None], axis=-1).min(axis=1)
        todo = [todo[i] for i in np.argsort(gap, kind="stable")]
        new: list[int] = []
        while todo and len(new) < GROW_BATCH:
            m = todo.pop(0)
            r, p = r_pred[m], pred[m]
            if not np.all(np.isfinite(p)) or p[0] < r or p[0] > W - 1 - r or p[1] < r or p[1] > H - 1 - r:
                mk.drop(m, "outside image")          # (m is unknown: its uv and radius are NaN)
                continue
            b = _look(img, p, r, search_px(r, near[m]))
            if b.status == "ok" and _size_ok(b.radius, r):
                mk.set_found(m, b, "found")
                new.append(m)
            else:
                mk.drop(m, "occluded" if b.status == "occluded" else "no ball found")
        added += len(new) - _drop_inconsistent(obj, mk, new, r_pred, image_size, doubt)
    return added


def find_markers_scaled(image: np.ndarray, object_points: np.ndarray, seeds: np.ndarray,
                        ball_diameter: np.ndarray | float | None = None, max_rounds: int = 12,
                        loo_reject: bool = True, shaded: bool = True):
    """Name every marker of one camera image from >= 6 seeds (M, 2) (NaN = not marked).

    ball_diameter: mm per marker (M,) or one number, or None to estimate it from
    the balls at the seeds. Returns (uv (M, 2) NaN = not used, status list, info
    dict: radius_px (M,), diameter_mm (the one used), rounds).
    """
    obj = np.asarray(object_points, float)
    seeds = np.asarray(seeds, float)
    M = len(obj)
    if seeds.shape != (M, 2):
        raise CalibrationError(f"marked points must be ({M}, 2) for {M} markers, got {seeds.shape}")
    marked = np.all(np.isfinite(seeds), axis=1)
    if marked.sum() < MIN_MARKERS:
        raise CalibrationError(
            f"only {int(marked.sum())} markers marked; mark at least {MIN_MARKERS} (non-coplanar) to start")
    H, W = image.shape[:2]
    out = (seeds[:, 0] < -0.5) | (seeds[:, 0] > W - 0.5) | (seeds[:, 1] < -0.5) | (seeds[:, 1] > H - 0.5)
    if (out & marked).any():
        ids = ", ".join(str(i + 1) for i in np.flatnonzero(out & marked))
        raise CalibrationError(f"marked points: marker(s) {ids} lie outside the {W}x{H} image")
    img = as_float_rgb(image)
    mk = Markers.unknown(M)
    # 1. the seeds: the ball at each click, its size unknown unless the object file gives it
    L0 = _camera(obj, seeds, (W, H))
    scale = px_per_mm(L0, obj)
    diam = None if ball_diameter is None else np.broadcast_to(np.asarray(ball_diameter, float), (M,)).copy()
    d_seeds = None
    if diam is None or not np.all(np.isfinite(diam)):
        d_est = seed_diameter(img, seeds, scale)
        if not np.isfinite(d_est):
            raise CalibrationError("no ball found at any marked point: are the marks on the balls "
                                   "(and is this the right image)?")
        logger.info("ball diameter estimated from the seeds: %.2f mm", d_est)
        d_seeds = d_est
        diam = np.where(np.isfinite(diam), diam, d_est) if diam is not None else np.full(M, d_est)
    for m in np.flatnonzero(marked):
        r = 0.5 * diam[m] * scale[m]
        snap = max(SNAP_MIN_PX, SNAP_RADII * r)
        b = _look(img, seeds[m], r, snap)
        # the search bounds the outline's start, not where its fit ends: a fit that wandered off
        # the click (tuning scene 7: 11 px, onto a column) is not a snap
        if b.status == "ok" and _size_ok(b.radius, r) and np.linalg.norm(b.centre - seeds[m]) <= snap + 0.5:
            mk.set_found(m, b, "marked+snapped")
        else:
            mk.set_clicked(m, seeds[m])
    _check_seeds(obj, seeds, mk, (W, H))
    # 2. predict, look, refit until nothing is added
    doubt = np.zeros(M, int)          # times a ball found for m did not fit the others
    rounds = 0
    for rounds in range(1, max_rounds + 1):  # noqa: B007 (the count is returned)
        if _grow_round(img, obj, mk, diam, d_seeds, doubt, (W, H)) == 0:
            break
    if loo_reject:
        # before the seeds are checked against the camera of the others: a ball found early from
        # the seeds' pinhole camera (a 7 px tolerance at 47 px) but 3.4 px off, half hidden, bent
        # that camera and 4 of 11 well-snapped seeds were dropped (tuning scene 4 at 47 px, cam 1)
        reject_unsupported(obj, mk.uv, mk.status)
        mk.settle()
    _check_snapped(img, obj, mk, diam, (W, H))
    balls = mk.balls()
    outline = balls & ~mk.by_model             # a lit-ball model's centre has no outline bias to take off
    if shaded and outline.sum() >= MIN_MARKERS:
        take_off_shading(img, mk, outline)
    if balls.any():
        mk.uv[balls] -= sphere_offset(_camera(obj, mk.uv, (W, H)), obj, diam)[balls]
    # 3. leave-one-out: a found ball the others do not support is dropped (seeds stay, flagged)
    if loo_reject:
        reject_unsupported(obj, mk.uv, mk.status)
        mk.settle()
    return mk.uv, mk.status, {"radius_px": mk.radius, "diameter_mm": diam, "rounds": rounds, "by_model": mk.by_model}
