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
the intensity-weighted centroid of the ball's region grown to a low,
noise-based threshold. Known limit: strongly directional light (one lit
side, the other near background level) pulls the centre towards the light
by up to ~1 px on 5 px balls; light the object diffusely.
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from labrig.geometry.dlt import project
from labrig.geometry.fit import MIN_MARKERS, fit_dlt, fit_pinhole_dlt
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


def ball_channel(image: np.ndarray, colour=None, off_colour_weight: float = 16.0) -> np.ndarray:
    """(H, W) float32 'ball-ness' in grey levels.

    colour=None: min over RGB (white balls are bright in every channel; a
    green belt or coloured bricks are not), or the image itself if grey.
    colour=(r, g, b): brightness along that colour minus ``off_colour_weight``
    times the distance from it, scaled so the colour itself scores 255, so
    shaded balls of that colour stay bright while white or coloured bricks
    drop out.
    """
    img = np.asarray(image)
    if img.ndim == 2:
        return img.astype(np.float32)
    if not (img.ndim == 3 and img.shape[2] == 3):
        raise CalibrationError(f"calibration image must be (H, W) or (H, W, 3), got shape {img.shape}")
    if colour is None:
        return img.min(axis=2).astype(np.float32)
    c = np.asarray(colour, dtype=np.float32)
    norm = float(np.linalg.norm(c))
    if c.shape != (3,) or not np.isfinite(norm) or norm < 1.0:
        raise CalibrationError(f"ball colour must be (r, g, b) and not black, got {colour!r}")
    f = img.astype(np.float32)
    a = f @ (c / norm)                                  # brightness along the ball colour
    off = np.linalg.norm(f - a[..., None] * (c / norm), axis=2)
    return np.clip((a - off_colour_weight * off) * (255.0 / norm), 0.0, 255.0)


def estimate_ball_colour(image: np.ndarray, seeds: np.ndarray, search_px: int = 3):
    """(r, g, b) median colour of the marked balls: at each marked point the brightest
    pixel within ``search_px`` (clicks are imprecise), averaged over its 3x3 block."""
    img = np.asarray(image)
    if img.ndim != 3:
        return None
    H, W = img.shape[:2]
    cols = []
    for x, y in np.asarray(seeds, float):
        if not np.isfinite(x):
            continue
        xi, yi = int(round(x)), int(round(y))
        xa, xb, ya, yb = max(0, xi - search_px), min(W, xi + search_px + 1), max(0, yi - search_px), min(H, yi + search_px + 1)
        if xa >= xb or ya >= yb:
            continue
        win = img[ya:yb, xa:xb].astype(float)
        j, i = np.unravel_index(np.argmax(win.sum(axis=2)), win.shape[:2])
        j, i = j + ya, i + xa
        cols.append(img[max(0, j - 1):j + 2, max(0, i - 1):i + 2].reshape(-1, 3).mean(axis=0))
    return tuple(float(v) for v in np.median(cols, axis=0)) if cols else None


def detect_balls(image: np.ndarray, min_radius: float = 2.0, max_radius: float = 25.0,
                 min_contrast: float = 20.0, min_roundness: float = 0.6, colour=None) -> Detections:
    """Bright round blobs (calibration balls) with sub-pixel centres.

    image: (H, W, 3) RGB or (H, W) grey, u8. Radii in pixels bound the blob
    size; ``min_contrast`` is the least top-hat peak (grey levels) a ball
    must reach; ``min_roundness`` is area / (pi r^2) with r half the larger
    bounding-box side; ``colour`` selects the ball colour (see :func:`ball_channel`).
    """
    if not 0 < min_radius < max_radius:
        raise CalibrationError(f"need 0 < min_radius < max_radius, got {min_radius}, {max_radius}")
    g = np.clip(ball_channel(image, colour), 0, 255).astype(np.uint8)
    g = cv2.GaussianBlur(g, (3, 3), 0)
    k = 2 * int(np.ceil(max_radius)) + 3
    # a square opening removes every blob that a k x k square cannot fit in (u8: fast)
    top8 = cv2.morphologyEx(g, cv2.MORPH_TOPHAT, cv2.getStructuringElement(cv2.MORPH_RECT, (k, k)))
    top = top8.astype(np.float32)
    otsu, _ = cv2.threshold(top8, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    thr = max(float(otsu), min_contrast / 2.0)
    n, labels, stats, _ = cv2.connectedComponentsWithStats((top > thr).astype(np.uint8), connectivity=8)
    sample = top8[::4, ::4]
    noise = 1.4826 * float(np.median(np.abs(sample - np.median(sample))))
    centers, radii, contrast = [], [], []
    H, W = g.shape
    for i in range(1, n):
        x0, y0, w, h, area = stats[i]
        r_seed = max(w, h) / 2.0
        if not (min_radius * 0.5 <= r_seed <= max_radius) or min(w, h) < 0.6 * max(w, h):
            continue
        if area / (np.pi * max(r_seed, 0.5) ** 2) < min_roundness:
            continue
        pad = int(np.ceil(r_seed)) + 3
        xa, xb, ya, yb = max(0, x0 - pad), min(W, x0 + w + pad), max(0, y0 - pad), min(H, y0 + h + pad)
        win = top[ya:yb, xa:xb]
        own = labels[ya:yb, xa:xb]
        peak = float(win[own == i].max())
        if peak < min_contrast:
            continue
        # intensity-weighted centroid over the ball's region at a low (noise-based)
        # threshold: exact for anti-aliased uniform or radially shaded balls
        t_low = max(4.0 * noise, 0.08 * peak, 3.0)
        wgt = np.clip(win - t_low, 0.0, None)
        wgt[(own != 0) & (own != i)] = 0.0                 # another blob's pixels
        # keep the low-threshold component that contains this blob (not a circle around
        # the lit part, which would cut off the dark side), widened by 1 px for the soft edge
        _, low = cv2.connectedComponents((wgt > 0).astype(np.uint8), connectivity=8)
        mine = np.unique(low[(own == i) & (low > 0)])
        region = cv2.dilate(np.isin(low, mine).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        wgt[~region] = 0.0
        yy, xx = np.mgrid[ya:yb, xa:xb]
        sw = float(wgt.sum())
        if sw <= 0:
            continue
        centers.append(((wgt * xx).sum() / sw, (wgt * yy).sum() / sw))
        radii.append(np.sqrt(np.count_nonzero(wgt) / np.pi))
        contrast.append(peak)
    if not centers:
        return Detections(np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    return Detections(np.array(centers, float), np.array(radii), np.array(contrast))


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
    if not (np.isfinite(snap_px) and snap_px > 0):
        raise CalibrationError(f"the snap distance must be a positive number of pixels, got {snap_px!r}")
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
