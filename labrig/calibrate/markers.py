"""Finding the calibration object's balls in a camera image, and naming them.

Clicking 25 balls per camera by hand (as the paper did in DLTdv5) is slow
and imprecise. Here the balls are found automatically with sub-pixel
centres, and the user only names (marks) at least 6 of them; a first DLT
from those predicts where the others must be, each prediction snaps to the
nearest unclaimed detection, and the fit is repeated until the assignment
stops changing. Markers hidden in a camera simply stay NaN.

Detection works on the per-pixel minimum of R, G, B: the white balls are
bright in every channel, the green belt and coloured bricks are not. A
white top-hat (image minus its morphological opening with a disc larger
than a ball) removes the slowly varying background; Otsu's threshold on it
gives blobs, kept when their size and roundness fit a ball; the centre is
the top-hat-weighted centroid of the blob.
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from labrig.calibrate.dlt import project
from labrig.calibrate.fit import MIN_MARKERS, fit_dlt, fit_pinhole_dlt
from labrig.errors import CalibrationError


SEED_PINHOLE_BELOW = 12
"""Below this many known markers the predictions come from a 7-parameter pinhole
fit: an 11-parameter DLT from 6-8 clicked markers can be off by 100+ px."""


@dataclasses.dataclass
class Detections:
    """Ball candidates in one image: centres (K, 2) px, radii (K,) px, contrast (K,)."""
    centers: np.ndarray
    radii: np.ndarray
    contrast: np.ndarray


def ball_channel(image: np.ndarray) -> np.ndarray:
    """(H, W) float32 'whiteness': min over RGB for colour images, the image itself if grey."""
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        return img.min(axis=2).astype(np.float32)
    if img.ndim == 2:
        return img.astype(np.float32)
    raise CalibrationError(f"calibration image must be (H, W) or (H, W, 3), got shape {img.shape}")


def detect_balls(image: np.ndarray, min_radius: float = 2.0, max_radius: float = 25.0,
                 min_contrast: float = 20.0, min_roundness: float = 0.6) -> Detections:
    """Bright round blobs (calibration balls) with sub-pixel centres.

    image: (H, W, 3) RGB or (H, W) grey, u8. Radii in pixels bound the blob
    size; ``min_contrast`` is the least top-hat peak (grey levels) a ball
    must reach; ``min_roundness`` is area / (pi r^2) with r half the larger
    bounding-box side.
    """
    if not 0 < min_radius < max_radius:
        raise CalibrationError(f"need 0 < min_radius < max_radius, got {min_radius}, {max_radius}")
    g = np.clip(ball_channel(image), 0, 255).astype(np.uint8)
    g = cv2.GaussianBlur(g, (3, 3), 0)
    k = 2 * int(np.ceil(max_radius)) + 3
    # a square opening removes every blob that a k x k square cannot fit in (u8: fast)
    top8 = cv2.morphologyEx(g, cv2.MORPH_TOPHAT, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
    top = top8.astype(np.float32)
    otsu, _ = cv2.threshold(top8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    thr = max(float(otsu), min_contrast / 2.0)
    mask = (top > thr).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return Detections(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    lab = labels.ravel()
    wgt = np.maximum(top.ravel() - thr, 0.0).astype(np.float64)
    ys, xs = np.divmod(np.arange(lab.size), g.shape[1])
    sw = np.bincount(lab, wgt, minlength=n)
    cx = np.bincount(lab, wgt * xs, minlength=n) / np.maximum(sw, 1e-12)
    cy = np.bincount(lab, wgt * ys, minlength=n) / np.maximum(sw, 1e-12)
    peak = np.zeros(n)
    np.maximum.at(peak, lab, top.ravel())
    area = stats[:, cv2.CC_STAT_AREA].astype(float)
    w, h = stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]
    r = np.maximum(w, h) / 2.0
    round_ = area / (np.pi * np.maximum(r, 0.5) ** 2)
    keep = ((r >= min_radius * 0.5) & (r <= max_radius) & (round_ >= min_roundness)
            & (np.minimum(w, h) >= 0.6 * np.maximum(w, h)) & (peak >= min_contrast))
    keep[0] = False
    return Detections(np.c_[cx, cy][keep], np.sqrt(area[keep] / np.pi), peak[keep])


def _check_in_image(uv: np.ndarray, image_size, what: str) -> None:
    if image_size is None:
        return
    W, H = image_size
    ok = np.all(np.isfinite(uv), axis=1)
    out = ok & ((uv[:, 0] < -0.5) | (uv[:, 0] > W - 0.5) | (uv[:, 1] < -0.5) | (uv[:, 1] > H - 0.5))
    if out.any():
        ids = ", ".join(str(i + 1) for i in np.flatnonzero(out))
        raise CalibrationError(f"{what}: marker(s) {ids} lie outside the {W}x{H} image")


def _assign(pred: np.ndarray, dets: np.ndarray, radius: np.ndarray, taken: np.ndarray) -> np.ndarray:
    """Index of the detection each prediction snaps to (-1 for none): nearest within
    its radius, each detection to at most one marker (the closest)."""
    M = len(pred)
    out = np.full(M, -1)
    if len(dets) == 0:
        return out
    d = np.linalg.norm(pred[:, None, :] - dets[None, :, :], axis=-1)    # (M, K)
    d[:, taken] = np.inf
    d[~np.isfinite(pred[:, 0])] = np.inf
    d[d > radius[:, None]] = np.inf
    while np.isfinite(d).any():
        m, k = np.unravel_index(np.argmin(d), d.shape)
        out[m] = k
        d[m, :] = np.inf
        d[:, k] = np.inf
    return out


def match_markers(object_points: np.ndarray, seeds: np.ndarray, detections: Detections | np.ndarray,
                  image_size: tuple[int, int] | None = None, snap_px: float = 10.0,
                  refine: bool = False, max_iter: int = 10):
    """Name detected balls from >= 6 marked markers.

    object_points (M, 3) mm; seeds (M, 2) marked pixel positions, NaN where
    not marked; detections from :func:`detect_balls` (or a (K, 2) array).
    Each marked marker snaps to the nearest detection within ``snap_px``
    (kept as marked when none is near: manual marking). Every other marker
    is predicted from the current set (a pinhole fit while fewer than
    SEED_PINHOLE_BELOW markers are known and image_size is given, the DLT
    after) and snapped within
    min(snap_px, half the distance to the nearest other prediction); the fit
    and assignment repeat until they stop changing.

    Returns (uv (M, 2) NaN = not found, status list of str per marker:
    "marked", "marked+snapped", "found" or "not found").
    """
    obj = np.asarray(object_points, dtype=float)
    seeds = np.asarray(seeds, dtype=float)
    if seeds.shape != (len(obj), 2):
        raise CalibrationError(f"marked points must be ({len(obj)}, 2) for {len(obj)} markers, got {seeds.shape}")
    dets = detections.centers if isinstance(detections, Detections) else np.asarray(detections, float).reshape(-1, 2)
    marked = np.all(np.isfinite(seeds), axis=1)
    if marked.sum() < MIN_MARKERS:
        raise CalibrationError(
            f"only {int(marked.sum())} markers marked; mark at least {MIN_MARKERS} (non-coplanar) to start")
    _check_in_image(seeds, image_size, "marked points")
    M = len(obj)
    uv = np.full((M, 2), np.nan)
    status = ["not found"] * M
    seed_det = _assign(np.where(marked[:, None], seeds, np.nan), dets, np.full(M, snap_px),
                       np.zeros(len(dets), bool))
    for m in np.flatnonzero(marked):
        uv[m] = dets[seed_det[m]] if seed_det[m] >= 0 else seeds[m]
        status[m] = "marked+snapped" if seed_det[m] >= 0 else "marked"
    taken = np.zeros(len(dets), bool)
    taken[seed_det[seed_det >= 0]] = True
    free = ~marked
    prev = None
    for _ in range(max_iter):
        n_known = int(np.all(np.isfinite(uv), axis=1).sum())
        if n_known < SEED_PINHOLE_BELOW and image_size is not None:
            L = fit_pinhole_dlt(obj, uv, image_size)     # well conditioned from few markers
        else:
            L = fit_dlt(obj, uv, refine=refine)
        pred = project(L, obj)
        if image_size is not None:
            W, H = image_size
            inside = (pred[:, 0] >= -0.5) & (pred[:, 0] <= W - 0.5) & (pred[:, 1] >= -0.5) & (pred[:, 1] <= H - 0.5)
            pred[~inside] = np.nan
        pd = np.linalg.norm(pred[:, None] - pred[None], axis=-1)
        pd[np.eye(M, dtype=bool)] = np.inf
        radius = np.minimum(snap_px, 0.5 * np.nan_to_num(pd, nan=np.inf).min(axis=1))
        pick = _assign(np.where(free[:, None], pred, np.nan), dets, radius, taken)
        if prev is not None and np.array_equal(pick, prev):
            break
        prev = pick
        new = np.where(free[:, None], np.nan, uv)
        found = free & (pick >= 0)
        new[found] = dets[pick[found]]
        uv = new
    for m in np.flatnonzero(free):
        status[m] = "found" if np.isfinite(uv[m, 0]) else "not found"
    return uv, status
