"""Automatic start: the four paws found in a trial's first frame without a click, and which are unsure.

``find_paws(source)`` looks at the first frame of every camera for paw-coloured
blobs (the rig's colour model: a paw is pink or pale, redder than green, unlike
fur, legs and belts), pairs the blobs of the two cameras of each side by the
DLT (reprojection error), keeps the 3D points at a paw's height above the
belt and on that side of the animal (world Y: right < 0 < left, relative to
the side's median), and names the foremost (world X, the running direction)
front and the other hind. A paw is *unsure* when no pair reprojects within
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


@dataclasses.dataclass
class FoundPaws:
    frame: int
    points: dict[tuple[int, int], np.ndarray]     # {(camera index, paw index): (u, v)} of the sure paws
    unsure: list[str]                             # "front_right" ...: the paws to click
    reproj_px: dict[int, float]                   # paw index -> worst reprojection error of its pair

    def as_points(self) -> Points:
        return Points({(self.frame, c, p): (float(xy[0]), float(xy[1])) for (c, p), xy in self.points.items()})


def blobs(rgb: np.ndarray, median_ksize: int = 3, prior: Appearance | None = None) -> list[tuple[float, float, int]]:
    """(u, v, area) of the tips of paw-coloured blobs in a full frame (prior: a learned paw colour model)."""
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
        out.append((u, v, area))
    return out


def _differs_side(a, b) -> bool:
    """Two options of a side name different 3D points (by more than 3 mm) for a paw."""
    return any(float(np.linalg.norm(np.subtract(a[k][:3], b[k][:3]))) > 3.0 for k in (1, 2))


def _side_options(src, coefs: np.ndarray, side: str, frame: int, max_reproj_px: float, z_range, front_hind_mm,
                  prior: Appearance | None = None):
    """[(cost, front (x, y, z, pair), hind (x, y, z, pair))] of a side, best first."""
    W, H = src.size
    cams = [c for c, s in enumerate(src.camera_sides) if s == side]
    if len(cams) != 2:
        raise TrackingError(f"the {side} side needs exactly 2 cameras")
    frames = [src.crop(c, frame, 0, 0, W, H) for c in cams]
    if any(f is None for f in frames):
        raise TrackingError(f"camera {src.camera_names[cams[0]]} or {src.camera_names[cams[1]]} has no frame "
                            f"{frame}: start on a frame every camera recorded")
    ba, bb = (blobs(np.ascontiguousarray(f), prior=prior) for f in frames)
    cands = []                                      # (reproj px, xyz, uv_a, uv_b)
    for ua in ba:
        for ub in bb:
            if max(ua[2], ub[2]) > 2.5 * min(ua[2], ub[2]):
                continue                            # one paw is about the same size in both cameras of a side
            uv = np.array([[ua[:2], ub[:2]]], float)
            xyz, _, _ = reconstruct(coefs[cams], uv)
            xyz = xyz[0]
            if not np.all(np.isfinite(xyz)) or not z_range[0] <= xyz[2] <= z_range[1]:
                continue
            err = float(np.linalg.norm(project(coefs[cams], xyz) - uv[0], axis=-1).max())
            if err <= 2.0 * max_reproj_px:
                cands.append((err, xyz, np.array(ua[:2]), np.array(ub[:2])))
    logger.info("automatic start, %s side: %d blobs in %s, %d in %s, %d pairs", side, len(ba),
                src.camera_names[cams[0]], len(bb), src.camera_names[cams[1]], len(cands))
    sign = -1.0 if side == "right" else 1.0
    out = []
    for i, a in enumerate(cands):
        for j, b in enumerate(cands):
            dx = float(a[1][0] - b[1][0])
            if i == j or not front_hind_mm[0] <= dx <= front_hind_mm[1]:
                continue
            if np.linalg.norm(a[2] - b[2]) <= 3 or np.linalg.norm(a[3] - b[3]) <= 3:
                continue                            # one blob is one paw
            # this side's paws lie farthest to this side (the other side's, seen under the body, ~20 mm across)
            cost = a[0] + b[0] - 0.2 * sign * (a[1][1] + b[1][1])
            out.append((cost, (*a[1], a), (*b[1], b)))
    out.sort(key=lambda t: t[0])
    return out[:12], cands


def find_paws(src, frame: int = 0, max_reproj_px: float = 3.0, z_range=(-3.0, 11.0),
              front_hind_mm=(15.0, 90.0), prior: Appearance | None = None) -> FoundPaws:
    """The paws of every side at ``frame`` (see module docstring; prior: the subject's learned colours)."""
    if src.calibration is None:
        raise TrackingError("automatic start needs a calibration: attach one (labrig calibrate)")
    coefs = lens_coefs_of(src.calibration)                 # through the calibration's lens model
    options, pairs = {}, {}
    for side in ("right", "left"):
        options[side], pairs[side] = _side_options(src, coefs, side, frame, max_reproj_px, z_range, front_hind_mm,
                                                   prior)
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
            continue
        opt, other = picks[side]
        sure = other is None
        taken = [opt[1][3], opt[2][3]]
        for paw in paws:
            err, xyz, ua, ub = opt[1 + (0 if paw_is_front(PAWS[paw]) else 1)][3]
            reproj[paw] = err
            # one of its blobs pairs almost as well with another blob: which one is the paw is unsure
            alike = [c for c in pairs[side] if not any(c is t for t in taken) and c[0] <= err + 1.5
                     and ((np.allclose(c[2], ua) and not np.allclose(c[3], ub))
                          or (np.allclose(c[3], ub) and not np.allclose(c[2], ua)))]
            if not sure or err > max_reproj_px or alike:
                unsure.append(PAWS[paw])
                continue
            points[cams[0], paw] = ua
            points[cams[1], paw] = ub
    return FoundPaws(frame, points, unsure, reproj)
