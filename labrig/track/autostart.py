"""Automatic start: the four paws found in a trial's first frame without a click, and which are unsure.

``find_paws(source)`` looks at the first frame of every camera for paw-coloured
blobs (the rig's colour model: a paw is pink or pale, redder than green, unlike
fur, legs and belts), pairs the blobs of the two cameras of each side by the
DLT (reprojection error), keeps the 3D points at a paw's height above the
belt and on that side of the animal, and names the foremost (world X, the
running direction) front and the other hind (closer than ``HIND_LARGER_BELOW_MM``: the larger
one hind, :func:`hind_told_apart`). The side comes from the body
as the camera pairs see it (:func:`head_point`): the largest paw-coloured
blob of each camera (the snout and ears), paired, is the head; when both
sides' pairs put it at the same place its world Y is the body's midline, and
a side keeps only the pairs on its own side of the midline and at most
``MAX_OUT_MM`` out (a pair beyond the midline is the other side's paw seen
under the body; the right cameras of a trial offset across the belt named
the left front paw front_right). A side's front and hind paws lie about as
far out (``LATERAL_COST`` per mm beyond ``LATERAL_TOL_MM``). A paw is
*unsure* (``FoundPaws.why`` says why) when no pair reprojects within
``max_reproj_px``, when a second pair explains it almost as well, or when the
two paws of a side are not a plausible front/hind distance apart; the caller
asks the user to click only those (``labrig track TRIAL`` without ``--init``
says which and writes the sure ones to an init file).

A blob's point is its tip (labrig.track.features.outline_bottom), the point
the tracker reports.

``prior``: the paw colour model learned on a previous trial of the same
subject (labrig.track.appearance, stored with its tracking run; found by
labrig.track.subject_prior): the paw-coloured pixels are then those within
its learned threshold, not the rig-wide constants (a belt or fur the
constants take for paw no longer hides the paws).
"""
from __future__ import annotations

import dataclasses
import logging

import cv2
import numpy as np

from labrig.geometry.dlt import project, reconstruct
from labrig.geometry.lens import lens_coefs_of
from labrig.conventions import PAWS, paw_is_front, paw_side
from labrig.errors import TrackingError
from labrig.track import features as ft
from labrig.track.appearance import Appearance
from labrig.track.init import Points

logger = logging.getLogger(__name__)

MIN_PINK = 18.0          # red - green of a paw pixel (pink or pale skin), after the median filter
MIN_RED = 90.0
MIN_AREA = 25            # px: smaller blobs are noise
MAX_AREA = 6000          # px: larger ones are not a paw (a pink belt, the whole animal)
NOTHING = 12.0           # cost of finding nothing on a side (a good pair of paws costs about -10..5)
HEAD_Z_MM = (10.0, 45.0)  # the snout and ears (the largest paw-coloured blob) are this high above the belt
HEAD_AGREE_MM = 8.0      # ... and the two sides' head points agree this well in X and Y (one head)
HEAD_REPROJ_PX = 10.0    # ... and their tips pair this well (not corresponding points exactly: a blob's bottom)
MAX_OUT_MM = 20.0        # a paw is at most this far out from the body's midline (world Y)
LATERAL_TOL_MM = 5.0     # a side's front and hind paws lie about as far out (world Y) ...
LATERAL_COST = 0.3       # ... each mm of lateral offset beyond the tolerance costs this
MAX_SHAPE_RATIO = 1.3    # a pair's blobs differ at most this much in size between its two cameras (shape_ratio)
HIND_LARGER_BELOW_MM = 15.0  # a side's front and hind paws closer than this along the belt (a trot's hind paw
HIND_AREA = 1.3          # landing near the front one) are named by size: the hind's blobs this much larger in both
CUT_MARGIN_PX = 0.4      # a merged blob's end is the paw when it reprojects this much better than the other end


@dataclasses.dataclass
class FoundPaws:
    frame: int
    points: dict[tuple[int, int], np.ndarray]     # {(camera index, paw index): (u, v)} of the sure paws
    unsure: list[str]                             # "front_right" ...: the paws to click
    reproj_px: dict[int, float]                   # paw index -> worst reprojection error of its pair
    why: dict[str, str] = dataclasses.field(default_factory=dict)   # unsure paw -> the reason

    def as_points(self) -> Points:
        return Points({(self.frame, c, p): (float(xy[0]), float(xy[1])) for (c, p), xy in self.points.items()})


def blobs(rgb: np.ndarray, median_ksize: int = 3, prior: Appearance | None = None) -> list[tuple]:
    """(u, v, area, width, height, xs, ys) of paw-coloured blobs in a full frame: (u, v) their tips, (xs, ys)
    their pixels (prior: a learned paw colour model)."""
    g, h, r, b = ft.channels_b(rgb, median_ksize)
    if prior is not None:
        mask = prior.pixels(r, g, b).astype(np.uint8)
    else:
        mask = ((r - g >= MIN_PINK) & (r >= MIN_RED) & (b >= g - 10.0)).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=4)
    out = []
    for k in range(1, n):
        area = int(stats[k, cv2.CC_STAT_AREA])
        if not MIN_AREA <= area <= MAX_AREA:
            continue
        x, y, w, hh = (int(stats[k, i]) for i in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP, cv2.CC_STAT_WIDTH,
                                                  cv2.CC_STAT_HEIGHT))
        if w > 6 * hh or hh > 6 * w or area < 0.45 * w * hh:    # a tail segment or an edge, not a paw
            continue
        ys, xs = np.nonzero(lab[y:y + hh, x:x + w] == k)
        u, v = ft.outline_bottom(xs + x, ys + y, 1.0)
        out.append((u, v, area, w, hh, xs + x, ys + y))
    return out


def _differs_side(a, b) -> bool:
    """Two options of a side name different 3D points (by more than 3 mm) for a paw."""
    return any(float(np.linalg.norm(np.subtract(a[k][:3], b[k][:3]))) > 3.0 for k in (1, 2))


def _side_blobs(src, side: str, frame: int, prior: Appearance | None) -> tuple[list[int], list[list]]:
    """The side's two cameras and the paw-coloured blobs of each at ``frame``."""
    W, H = src.size
    cams = [c for c, s in enumerate(src.camera_sides) if s == side]
    if len(cams) != 2:
        raise TrackingError(f"the {side} side needs exactly 2 cameras")
    frames = [src.crop(c, frame, 0, 0, W, H) for c in cams]
    if any(f is None for f in frames):
        raise TrackingError(f"camera {src.camera_names[cams[0]]} or {src.camera_names[cams[1]]} has no frame "
                            f"{frame}: start on a frame every camera recorded")
    return cams, [blobs(np.ascontiguousarray(f), prior=prior) for f in frames]


def head_point(coefs: np.ndarray, cams: list[int], side_blobs: list[list]) -> np.ndarray | None:
    """3D of the head (the largest paw-coloured blob of each camera, paired: snout and ears), or None.

    Its world Y is the body's midline (within ~3 mm on the simulated families): which side of the
    animal a paw seen by this camera pair is on."""
    if not all(side_blobs):
        return None
    big = [max(b, key=lambda t: t[2]) for b in side_blobs]
    uv = np.array([[big[0][:2], big[1][:2]]], float)
    xyz = reconstruct(coefs[cams], uv)[0][0]
    if not np.all(np.isfinite(xyz)) or not HEAD_Z_MM[0] <= xyz[2] <= HEAD_Z_MM[1]:
        return None
    err = float(np.linalg.norm(project(coefs[cams], xyz) - uv[0], axis=-1).max())
    return xyz if err <= HEAD_REPROJ_PX else None


def _px_per_mm(coefs: np.ndarray, cams: list[int], xyz: np.ndarray, axis: int) -> np.ndarray:
    """Each camera's image px per mm along world ``axis`` (0: X, along the belt; 2: Z, up) at ``xyz``."""
    step = np.zeros(3)
    step[axis] = 1.0
    return np.linalg.norm(project(coefs[cams], xyz + step) - project(coefs[cams], xyz), axis=-1)


def shape_ratio(coefs: np.ndarray, cams: list[int], xyz: np.ndarray, ua, ub) -> float:
    """How much the two cameras' blobs of a pair differ in size (>= 1; each camera's px per mm at ``xyz``
    taken out): the largest ratio of their widths (along the belt, world X), heights (world Z) and areas.

    One paw looks about as large in both cameras of a side (ratio <= 1.23 on the tuning families' right
    pairs). A blob that is two paws run together (the far side's paw seen under the body touching this
    one) is 1.3-1.9 times as wide or as large; its tip (the centroid column's bottom) lies between the
    two paws, 5-14 px off, yet along the epipolar line (the cameras of a side are side by side), so the
    pair's reprojection error stays at 1-3.5 px and does not show it."""
    sx, sz = _px_per_mm(coefs, cams, xyz, 0), _px_per_mm(coefs, cams, xyz, 2)
    rw = (ua[3] / sx[0]) / (ub[3] / sx[1])
    rh = (ua[4] / sz[0]) / (ub[4] / sz[1])
    ra = (ua[2] / (sx[0] * sz[0])) / (ub[2] / (sx[1] * sz[1]))
    return float(max(max(r, 1.0 / r) for r in (rw, rh, ra)))


def _pair(coefs: np.ndarray, cams: list[int], ua, ub) -> tuple[float, np.ndarray, float]:
    """(reprojection error px, 3D, shape_ratio) of two blobs' tips as one paw."""
    uv = np.array([[ua[:2], ub[:2]]], float)
    xyz = reconstruct(coefs[cams], uv)[0][0]
    if not np.all(np.isfinite(xyz)):
        return np.inf, xyz, np.inf
    err = float(np.linalg.norm(project(coefs[cams], xyz) - uv[0], axis=-1).max())
    return err, xyz, shape_ratio(coefs, cams, xyz, ua, ub)


def _cut_merged(coefs: np.ndarray, cams: list[int], ua, ub, xyz: np.ndarray, max_reproj_px: float,
                max_ratio: float):
    """A pair whose larger blob is two paws run together, with that blob cut to the paw's end:
    (ua, ub, err, xyz, ratio), or None when no end is clearly the paw.

    Each end of the larger blob, as wide as the other camera's blob (scaled by the cameras' px per mm),
    is paired with the other blob; an end is the paw when it pairs within ``max_reproj_px``, its size
    agrees (``max_ratio``) and it reprojects ``CUT_MARGIN_PX`` better than the other end (the two ends
    lie near one epipolar line, so the margin is small but, on the tuning families, on the right side)."""
    sx = _px_per_mm(coefs, cams, xyz, 0)
    big = 0 if ua[2] / sx[0] ** 2 >= ub[2] / sx[1] ** 2 else 1
    blob, other = (ua, ub) if big == 0 else (ub, ua)
    xs, ys = blob[5], blob[6]
    width = other[3] * sx[big] / sx[1 - big]
    ends = []
    for keep in (xs < xs.min() + width, xs > xs.max() - width):
        if keep.sum() < MIN_AREA or keep.all():
            continue
        kx, ky = xs[keep], ys[keep]
        mid = 0.5 * (kx.min() + kx.max())           # its middle column (the other paw's pixels pull a centroid)
        tip = ft.outline_bottom(kx[np.abs(kx - mid) <= 1.0], ky[np.abs(kx - mid) <= 1.0], 1.0)
        cut = (*tip, int(keep.sum()), int(np.ptp(kx)) + 1, int(np.ptp(ky)) + 1, kx, ky)
        a, b = (cut, other) if big == 0 else (other, cut)
        err, p3, ratio = _pair(coefs, cams, a, b)
        if np.all(np.isfinite(p3)):
            ends.append((err, a, b, p3, ratio))
    ends.sort(key=lambda t: t[0])
    if not ends or ends[0][0] > max_reproj_px or ends[0][4] > max_ratio \
            or (len(ends) > 1 and ends[1][0] - ends[0][0] < CUT_MARGIN_PX):
        return None
    err, a, b, p3, ratio = ends[0]
    return a, b, err, p3, ratio


def hind_told_apart(dx_mm: float, front_areas, hind_areas) -> bool:
    """Whether a side's two pairs, the front one ``dx_mm`` ahead along the belt, are plausibly its front and
    hind paws by their order alone, or, closer than ``HIND_LARGER_BELOW_MM``, by size: the hind's blobs
    ``HIND_AREA`` times as large as the front's in both cameras (front_areas, hind_areas: px per camera).

    Traced on tuning brown-green-trot seed 1, frame 0: the right hind paw 11.8 mm behind the front one, its
    blobs about twice as large (628/620 px against 315/285 px); with front and hind at least 15 mm apart the
    side had no pair of paws. Closer than that, which is foremost does not name them (a hind paw lands near,
    on white-grey-fast up to 6 mm ahead of, the front one): the sole's size does (the hind paw is longer)."""
    return dx_mm >= HIND_LARGER_BELOW_MM or all(h >= HIND_AREA * f for f, h in zip(front_areas, hind_areas))


def _side_options(src, coefs: np.ndarray, side: str, cams: list[int], side_blobs: list[list], max_reproj_px: float,
                  z_range, front_hind_mm, lateral_cost: float = LATERAL_COST, midline: float | None = None,
                  max_out_mm: float = MAX_OUT_MM, max_shape_ratio: float = MAX_SHAPE_RATIO):
    """[(cost, front (x, y, z, pair), hind (x, y, z, pair))] of a side, best first.

    ``midline``: the body's world Y (:func:`head_point`); a pair on the other side of it is the other
    side's paw seen under the body, not one of this side's."""
    ba, bb = side_blobs
    sign = -1.0 if side == "right" else 1.0
    cands = []                                      # (reproj px, xyz, uv_a, uv_b, shape_ratio, areas)
    for ua in ba:
        for ub in bb:
            if max(ua[2], ub[2]) > 2.5 * min(ua[2], ub[2]):
                continue                            # one paw is about the same size in both cameras of a side
            err, xyz, ratio = _pair(coefs, cams, ua, ub)
            if not np.all(np.isfinite(xyz)):
                continue
            if ratio > max_shape_ratio:             # two paws run together in one camera: the paw is one end of it
                pa, pb, err, xyz, ratio = _cut_merged(coefs, cams, ua, ub, xyz, max_reproj_px, max_shape_ratio) \
                    or (ua, ub, err, xyz, ratio)
            else:
                pa, pb = ua, ub
            if not z_range[0] <= xyz[2] <= z_range[1]:
                continue
            if midline is not None and not 0.0 < sign * (xyz[1] - midline) <= max_out_mm:
                continue                            # beyond the body's midline: the other side's paw; too far out: no paw
            if err <= 2.0 * max_reproj_px:
                cands.append((err, xyz, np.array(pa[:2]), np.array(pb[:2]), ratio, (pa[2], pb[2])))
    logger.info("automatic start, %s side: %d blobs in %s, %d in %s, %d pairs", side, len(ba),
                src.camera_names[cams[0]], len(bb), src.camera_names[cams[1]], len(cands))
    out = []
    for i, a in enumerate(cands):
        for j, b in enumerate(cands):
            dx = float(a[1][0] - b[1][0])
            if i == j or not front_hind_mm[0] <= dx <= front_hind_mm[1]:
                continue
            if not hind_told_apart(dx, a[5], b[5]):
                continue                            # paws this close: the hind one is told by its larger sole
            if np.linalg.norm(a[2] - b[2]) <= 3 or np.linalg.norm(a[3] - b[3]) <= 3:
                continue                            # one blob is one paw
            # this side's paws lie farthest to this side (the other side's, seen under the body, ~20 mm across)
            cost = a[0] + b[0] - 0.2 * sign * (a[1][1] + b[1][1])
            # ... and both about as far out: a front paw of this side and a far-side paw seen under the
            # body are 15-25 mm apart across (the body's side, from the camera pair's 3D)
            cost += lateral_cost * max(0.0, abs(float(a[1][1] - b[1][1])) - LATERAL_TOL_MM)
            out.append((cost, (*a[1], a), (*b[1], b)))
    out.sort(key=lambda t: t[0])
    return out[:12], cands


def find_paws(src, frame: int = 0, max_reproj_px: float = 4.5, z_range=(-3.0, 11.0),
              front_hind_mm=(3.0, 90.0), prior: Appearance | None = None,
              lateral_cost: float = LATERAL_COST, use_midline: bool = True, max_out_mm: float = MAX_OUT_MM,
              max_shape_ratio: float = MAX_SHAPE_RATIO) -> FoundPaws:
    """The paws of every side at ``frame`` (see module docstring; prior: the subject's learned colours)."""
    if src.calibration is None:
        raise TrackingError("automatic start needs a calibration: attach one (labrig calibrate)")
    coefs = lens_coefs_of(src.calibration)                 # through the calibration's lens model
    options, pairs = {}, {}
    seen = {side: _side_blobs(src, side, frame, prior) for side in ("right", "left")}
    heads = [head_point(coefs, *seen[side]) for side in seen]
    midline = None
    if use_midline and heads[0] is not None and heads[1] is not None \
            and float(np.linalg.norm(heads[0][:2] - heads[1][:2])) <= HEAD_AGREE_MM:
        midline = float(0.5 * (heads[0][1] + heads[1][1]))     # both sides see the same head
    logger.info("automatic start: the body's midline at world Y %s", "unknown" if midline is None else f"{midline:.1f} mm")
    for side in ("right", "left"):
        options[side], pairs[side] = _side_options(src, coefs, side, *seen[side], max_reproj_px, z_range,
                                                   front_hind_mm, lateral_cost, midline, max_out_mm,
                                                   max_shape_ratio)
    # the four paws together: the front paws of both sides, and the hind paws, are near each other in X
    # (a pink thing far behind, the tail's end on the belt, is not a paw)
    # a side may find nothing (both its paws hidden): its option is None, at a cost NOTHING
    joint = []
    for a in options["right"] + [None]:
        for b in options["left"] + [None]:
            if a is None or b is None:
                joint.append(((a or b or (NOTHING,))[0] + NOTHING, a, b))
                continue
            gap = abs(a[1][0] - b[1][0]) + abs(a[2][0] - b[2][0])
            # ... and a right paw lies to the right (world Y lower) of the left paw of its girdle
            across = min(b[1][1] - a[1][1], b[2][1] - a[2][1])
            if abs(a[1][0] - b[1][0]) <= 45.0 and abs(a[2][0] - b[2][0]) <= 45.0 and across >= 6.0:
                joint.append((a[0] + b[0] + 0.05 * gap, a, b))
    joint.sort(key=lambda t: t[0])
    points: dict[tuple[int, int], np.ndarray] = {}
    unsure: list[str] = []
    reproj: dict[int, float] = {}
    why: dict[str, str] = {}
    best = joint[0]
    close = [j for j in joint[1:] if j[0] <= best[0] + 1.0]
    picks = {}
    for k, side in ((1, "right"), (2, "left")):
        if best[k] is not None:
            picks[side] = (best[k], next((j[k] for j in close if j[k] is None or _differs_side(j[k], best[k])),
                                         None))
    for side in ("right", "left"):
        cams = [c for c, s in enumerate(src.camera_sides) if s == side]
        paws = [p for p, name in enumerate(PAWS) if paw_side(name) == side]
        if side not in picks:
            unsure += [PAWS[p] for p in paws]
            why.update({PAWS[p]: "no pair of paws on the side" for p in paws})
            continue
        opt, other = picks[side]
        sure = other is None
        taken = [opt[1][3], opt[2][3]]
        for paw in paws:
            err, xyz, ua, ub, ratio, _ = opt[1 + (0 if paw_is_front(PAWS[paw]) else 1)][3]
            reproj[paw] = err
            # one of its blobs pairs almost as well with another blob: which one is the paw is unsure
            alike = [c for c in pairs[side] if not any(c is t for t in taken) and c[0] <= err + 1.5
                     and ((np.allclose(c[2], ua) and not np.allclose(c[3], ub))
                          or (np.allclose(c[3], ub) and not np.allclose(c[2], ua)))]
            if not sure or err > max_reproj_px or alike or ratio > max_shape_ratio:
                unsure.append(PAWS[paw])
                why[PAWS[paw]] = ("another choice of the side is almost as good" if not sure else
                                  f"reprojection {err:.1f} px" if err > max_reproj_px else
                                  "one of its blobs pairs almost as well with another" if alike else
                                  f"its blobs differ {ratio:.2f} times in size between {src.camera_names[cams[0]]} "
                                  f"and {src.camera_names[cams[1]]} (two paws run together in one?)")
                continue
            points[cams[0], paw] = ua
            points[cams[1], paw] = ub
    if why:
        logger.info("automatic start: unsure %s", "; ".join(f"{k}: {v}" for k, v in why.items()))
    return FoundPaws(frame, points, unsure, reproj, why)
