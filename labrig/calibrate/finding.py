"""Naming every visible marker from >= 6 seeds: predict, look at the predicted size, refit.

Why this module exists: the balls of a real object may be small, white on
light-grey columns, lit from one side, in front of a busy background; a
detector that first finds every ball-like blob in the whole image and then
names them finds none of those (issue 15). Here the camera model does the
finding: the seed markers (clicked, >= 6) fit a camera; it predicts every
other marker's position and apparent size (ball diameter from the object
file, else estimated from the seeds); each prediction is searched for in a
window scaled to it (labrig.calibrate.look; labrig.calibrate.ball_finder.find_ball: outline fit, not an
intensity centroid; where the outline is smaller than predicted, a lit cap, the
model of the lit ball of labrig.calibrate.shading; labrig.calibrate.shading_bias takes the outline's
shading bias off); the camera is refitted with what was found and the
rest is predicted again, until nothing more is added (where the markers found then fit their camera
badly, the search is made again with the unsnapped clicks left out of it). Leave-one-out rejects found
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

import logging

import numpy as np

from labrig.calibrate.apparent import px_per_mm, sphere_offset
from labrig.calibrate.ball_finder import as_float_rgb
from labrig.calibrate.lenscam import projector
from labrig.calibrate.look import look as _look
from labrig.calibrate.look import size_ok as _size_ok
from labrig.calibrate.marker_state import Markers
from labrig.calibrate.outliers import reject_unsupported
from labrig.calibrate.seedcam import pinhole_from_seeds
from labrig.calibrate.seeds import check_seeds, seed_diameter
from labrig.calibrate.shading_bias import take_off_shading
from labrig.geometry.dlt import project
from labrig.geometry.fit import MIN_MARKERS, fit_dlt
from labrig.errors import CalibrationError

logger = logging.getLogger(__name__)

PINHOLE_BELOW = 12
"""Below this many known markers the camera is the 7-parameter pinhole fit of labrig.calibrate.seedcam
(and the found balls are judged with its looser tolerance, the seeds not checked against it)."""
PREDICT_PINHOLE_BELOW = 16
"""... and the markers still to be found are predicted by that pinhole until this many are known: it
cannot bend toward a few wrong balls the way the 11-parameter DLT can. With the DLT from 12, the markers
found near six seeds at one end of the object extrapolated the far end 5-6 px off, where growth took
circles on the studs' edges, each bending the camera toward the next (tuning scene 28 cam 3 and scene 12
at 8 px cam 1: true-marker RMS 3.6 and 6.3 px); from 16 both are found whole. (PINHOLE_BELOW itself at 16,
which also keeps the looser tolerance that long, grew a camera around two swapped seeds to 19 markers at
0.86 px RMS that passed the gates: tests/calibrate/test_screen.py.)"""
TOO_FAR = "too far from its prediction"
UNFOUND = ("outside image", "occluded", "no ball found", TOO_FAR, "rejected by leave-one-out")


def _camera(obj, uv, image_size, pinhole_below: int = PINHOLE_BELOW):
    n = int(np.all(np.isfinite(uv), axis=1).sum())
    if n < pinhole_below:
        return pinhole_from_seeds(obj, uv, image_size)
    return fit_dlt(obj, uv, refine=True)


MAX_DOUBT = 3
SNAP_MIN_PX, SNAP_RADII, SNAP_TOL_PX = 3.0, 0.4, 0.75
"""A seed snaps to a ball centred within max(3 px, 0.4 radius) of the click (a click is on the ball;
0.8 radius let a click snap to a neighbour or a column edge: tuning scenes 1-5, 5 seeds > 3 px off)."""


SIZE_DRIFT = 0.10
"""The size from the balls found may differ from the seeds' by this share at most."""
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


CLICKS_OUT_FROM = 5
"""In the second search (RETRY_RMS_PX), once this many balls are found (seeds snapped included), the
seeds kept at their clicks (not snapped: 1-5 px off, where a ball found is 0.1-0.3 px) are left out of
the camera that predicts and judges the markers being found; they are looked for again once the DLT
predicts (_grow_round). Kept in, one click 3-5 px off bent the seeds' pinhole camera at the far end of
the object, where 3-at-a-time growth then took the neighbouring balls, each consistent with the last
(tuning scenes at 6-7 px: 9 cam 1, 10 cams 2 and 3, 1 cam 3: markers found 3-40 px off). Not the first
search: a camera on a few balls next to each other extrapolates worse than with the clicks around them
(scene 2 at 6 px cam 3: 2 seeds snapped, 4 clicks, then 6 markers 5-9 px off)."""


def _fit_uv(mk: Markers, clicks_out: bool) -> np.ndarray:
    """The markers' positions the camera is fitted to while markers are found (CLICKS_OUT_FROM)."""
    balls = mk.balls()
    if not clicks_out or balls.sum() < CLICKS_OUT_FROM:
        return mk.uv
    uv = mk.uv.copy()
    uv[~balls] = np.nan
    return uv


def _drop_inconsistent(obj, mk: Markers, new, r_pred, image_size, doubt, clicks_out: bool = False) -> int:
    """Set aside, worst first, the markers found this round that the camera refitted with
    everything does not put where they were found (a neighbouring ball found from a poor
    early prediction); they are tried again next round. Returns how many were dropped."""
    dropped = 0
    new = list(new)
    while new:
        fit = _fit_uv(mk, clicks_out)
        L = _camera(obj, fit, image_size)
        res = np.linalg.norm(project(L, obj) - mk.uv, axis=1)
        n = int(np.all(np.isfinite(fit), axis=1).sum())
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


def _predict(obj, mk: Markers, diam, d_seeds, image_size, clicks_out: bool = False):
    """(predicted uv (M, 2), predicted radius px (M,), distance px to the nearest other prediction)
    from the camera of the known markers; updates diam from the balls found (within SIZE_DRIFT)."""
    L = _camera(obj, _fit_uv(mk, clicks_out), image_size, PREDICT_PINHOLE_BELOW)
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


def _grow_round(img, obj, mk: Markers, diam, d_seeds, doubt, image_size, clicks_out: bool = False) -> int:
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
        pred, r_pred, near = _predict(obj, mk, diam, d_seeds, image_size, clicks_out)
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
        added += len(new) - _drop_inconsistent(obj, mk, new, r_pred, image_size, doubt, clicks_out)
    return added


def _search(img, obj, mk: Markers, diam, d_seeds, image_size, max_rounds: int, loo_reject: bool,
            clicks_out: bool) -> int:
    """From the seeds in mk: predict, look, refit until nothing is added, then the found balls the
    others do not support are dropped and the seeds checked again. Returns the rounds."""
    doubt = np.zeros(len(obj), int)          # times a ball found for m did not fit the others
    rounds = 0
    for rounds in range(1, max_rounds + 1):  # noqa: B007 (the count is returned)
        if _grow_round(img, obj, mk, diam, d_seeds, doubt, image_size, clicks_out) == 0:
            break
    if loo_reject:
        # before the seeds are checked against the camera of the others: a ball found early from
        # the seeds' pinhole camera (a 7 px tolerance at 47 px) but 3.4 px off, half hidden, bent
        # that camera and 4 of 11 well-snapped seeds were dropped (tuning scene 4 at 47 px, cam 1)
        reject_unsupported(obj, mk.uv, mk.status)
        mk.settle()
    _check_snapped(img, obj, mk, diam, image_size)
    return rounds


RETRY_RMS_PX = 0.4
"""A search whose markers its camera fits worse than this (RMS px, _fit_rms) is searched again from the
same seeds with the clicks left out once balls carry the camera (CLICKS_OUT_FROM), and the search its
camera fits better (by 20%, with at most one marker fewer) is kept. Tuning scenes 1-12 at 6-8 px and 1,
3, 4, 13, 1284, 1735 at their size: the cameras whose markers ended 3-40 px off (labels taken from
neighbouring balls) fitted at 0.47-1.1 px; the others at 0.17 px median, 90% below 0.32 px."""


def _fit_rms(obj, mk: Markers) -> float:
    """RMS (px) of the camera fitted to the known markers (the DLT, with the lens's k1 where it fits
    better: labrig.calibrate.lenscam.projector); inf when too few are known."""
    known = mk.known()
    if known.sum() < PINHOLE_BELOW:
        return float("inf")
    proj = projector(obj, mk.uv)
    return float(np.sqrt(np.mean(np.sum((proj(obj[known]) - mk.uv[known]) ** 2, axis=1))))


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
    check_seeds(obj, seeds, mk, (W, H))
    # 2. predict, look, refit until nothing is added; again without the clicks where that fitted badly
    start, diam0 = mk.copy(), diam.copy()
    rounds = _search(img, obj, mk, diam, d_seeds, (W, H), max_rounds, loo_reject, clicks_out=False)
    rms = _fit_rms(obj, mk)
    if RETRY_RMS_PX < rms < np.inf:          # (too few found for a DLT: the seeds' own failure, reported as it is)
        mk2, diam2 = start, diam0
        rounds2 = _search(img, obj, mk2, diam2, d_seeds, (W, H), max_rounds, loo_reject, clicks_out=True)
        rms2 = _fit_rms(obj, mk2)
        logger.info("markers fitted at %.2f px RMS; searched again without the clicks: %.2f px", rms, rms2)
        if rms2 < 0.8 * rms and mk2.n_known() >= mk.n_known() - 1:
            mk, diam, rounds = mk2, diam2, rounds2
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
