"""Per-superpixel statistics and the 8 features of the paper's Eq. 3, vectorised.

Everything here is pure numpy on one sub-image: channel images (green, hue,
red after the median filter), a label image from labrig.track.superpixels and
the crop's offset in the frame. Per-superpixel means come from np.bincount
(no Python loop over labels). Hue is an angle (OpenCV 0..180): its mean is the
circular mean and its differences are circular, so a pink paw whose hue
straddles 0/180 is not split in two (the original code used linear means).
The per-superpixel sums are one numba pass over the pixels (the same sums
np.bincount gives, plus the max row, ~5x faster than bincount + maximum.at).

F7/F8 use a superpixel's (mean column, max row) as in the original code (y is
down, so max row is the lowest point). The reported paw point is the blob's
centroid (the simulated rig's ground truth) or its tip (lowest point).
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from numpy.typing import ArrayLike
from numba import njit

from labrig.errors import TrackingError
from labrig.track.paw_region import edge_centre_u, recentred

HUE_PERIOD = 180.0
_COS = np.cos(np.arange(180) * (2 * np.pi / 180.0))
_SIN = np.sin(np.arange(180) * (2 * np.pi / 180.0))


def crop_window(center: ArrayLike, half: tuple[int, int], size: tuple[int, int]) -> tuple[int, int, int, int] | None:
    """(x0, y0, x1, y1), end exclusive, of a (2*hx+1) x (2*hy+1) window clipped to the frame.

    center (u, v) in pixels; half (hx, hy); size (W, H). Returns None when the
    centre is not finite or the window lies entirely outside the frame.
    """
    u, v = float(center[0]), float(center[1])
    if not (np.isfinite(u) and np.isfinite(v)):
        return None
    W, H = size
    hx, hy = half
    x0, x1 = max(0, int(round(u)) - hx), min(W, int(round(u)) + hx + 1)
    y0, y1 = max(0, int(round(v)) - hy), min(H, int(round(v)) + hy + 1)
    if x1 - x0 < 4 or y1 - y0 < 4:
        return None
    return x0, y0, x1, y1


def channels(rgb: np.ndarray, median_ksize: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(green, hue, red) float32 images of an RGB u8 crop after a median filter (ksize 1 = none)."""
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise TrackingError(f"expected an (H, W, 3) uint8 RGB crop, got {rgb.dtype} {rgb.shape}")
    if median_ksize > 1:
        rgb = cv2.medianBlur(np.ascontiguousarray(rgb), int(median_ksize))
    hue = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)[..., 0]
    return rgb[..., 1].astype(np.float32), hue.astype(np.float32), rgb[..., 0].astype(np.float32)


def channels_b(rgb: np.ndarray, median_ksize: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(green, hue, red, blue) float32 images of an RGB u8 crop after a median filter (labrig.track.appearance)."""
    if median_ksize > 1 and rgb.dtype == np.uint8 and rgb.ndim == 3:
        rgb = cv2.medianBlur(np.ascontiguousarray(rgb), int(median_ksize))
    g, h, r = channels(rgb, 1)
    return g, h, r, rgb[..., 2].astype(np.float32)


@dataclasses.dataclass
class SuperpixelStats:
    """Per-superpixel means; arrays of shape (K,). u, v in frame pixels."""
    count: np.ndarray
    g: np.ndarray
    h: np.ndarray
    r: np.ndarray
    u: np.ndarray        # mean column
    v: np.ndarray        # mean row
    vmax: np.ndarray     # lowest row (max v): the tip of a paw's bottom superpixel
    b: np.ndarray | None = None   # mean blue (when given: labrig.track.appearance)

    @property
    def n(self) -> int:
        return self.count.shape[0]

    def point(self, k: int) -> tuple[float, float]:
        return float(self.u[k]), float(self.vmax[k])


def superpixel_stats(labels: np.ndarray, green: np.ndarray, hue: np.ndarray, red: np.ndarray,
                     x0: int = 0, y0: int = 0, blue: np.ndarray | None = None) -> SuperpixelStats:
    """Means of the channels and coordinates per label (labels dense 0..K-1); blue's too when given."""
    lab = np.ascontiguousarray(labels, dtype=np.int32)
    K = int(lab.max()) + 1
    f32 = np.float32
    acc = _accumulate(lab, np.ascontiguousarray(green, f32), np.ascontiguousarray(hue, f32), _COS, _SIN,
                      np.ascontiguousarray(red, f32), np.ascontiguousarray(green if blue is None else blue, f32), K)
    cnt = acc[:, 0]
    safe = np.maximum(cnt, 1)
    hmean = (np.arctan2(acc[:, 3], acc[:, 2]) * (HUE_PERIOD / (2 * np.pi))) % HUE_PERIOD
    return SuperpixelStats(count=cnt, g=acc[:, 1] / safe, h=hmean, r=acc[:, 4] / safe,
                           u=acc[:, 5] / safe + x0, v=acc[:, 6] / safe + y0, vmax=acc[:, 7] + y0,
                           b=None if blue is None else acc[:, 8] / safe)


@njit(cache=True)
def _accumulate(lab: np.ndarray, g: np.ndarray, hue: np.ndarray, cos_t: np.ndarray, sin_t: np.ndarray,
                r: np.ndarray, b: np.ndarray, K: int) -> np.ndarray:
    """One pass over the pixels: count, sums of g, cos h, sin h, r, col, row; max row; sum of b.

    cos_t, sin_t: tables per whole hue (OpenCV's are integers 0..179; others are rounded)."""
    acc = np.zeros((K, 9))
    acc[:, 7] = -1.0
    H, W = lab.shape
    for y in range(H):
        for x in range(W):
            k = lab[y, x]
            i = int(hue[y, x] + 0.5) % 180
            acc[k, 0] += 1.0; acc[k, 1] += g[y, x]; acc[k, 2] += cos_t[i]; acc[k, 3] += sin_t[i]
            acc[k, 4] += r[y, x]; acc[k, 5] += x; acc[k, 6] += y; acc[k, 8] += b[y, x]
            if y > acc[k, 7]:
                acc[k, 7] = y
    return acc


def hue_diff(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Circular absolute difference of OpenCV hues (0..180)."""
    d = np.abs(np.asarray(a, dtype=np.float64) - b) % HUE_PERIOD
    return np.minimum(d, HUE_PERIOD - d)


def eq3_features(st: SuperpixelStats, ref0: ArrayLike, prev: ArrayLike, corner: ArrayLike,
                 predicted: ArrayLike) -> np.ndarray:
    """(K, 8) features F1..F8 of Eq. 3.

    ref0, prev: (g, h, r) of the paw at initialisation and in the previous frame
    (raw colour values, never normalised ones); corner: (u, v) of the sub-image's
    bottom corner B; predicted: (u, v) of the prediction P. F7/F8 use the
    superpixel's point (mean column, max row).
    """
    F = np.empty((st.n, 8))
    F[:, 0] = np.abs(st.g - ref0[0]); F[:, 1] = np.abs(st.g - prev[0])
    F[:, 2] = hue_diff(st.h, ref0[1]); F[:, 3] = hue_diff(st.h, prev[1])
    F[:, 4] = np.abs(st.r - ref0[2]); F[:, 5] = np.abs(st.r - prev[2])
    F[:, 6] = np.hypot(st.u - corner[0], st.vmax - corner[1])
    F[:, 7] = np.hypot(st.u - predicted[0], st.vmax - predicted[1])
    return F


RECENTRE_REACH = 1.6      # recentre: the blob is looked at this many paw lengths around the chosen superpixel
RECENTRE_STEPS = 6        # ... and the disc moved at most this many times
EDGE_REACH = 3            # edge_centre_u: the paw's and the background's colours from this many px past the band
EDGE_CONTRAST = 30.0      # ... and a blend weighed only where they differ by at least this (RGB distance)
EDGE_MAX_SHIFT = 1.0      # ... and the weighted column taken only within this many px of the plain one: a 1-px band's
                          # blends move a paw's centroid by well under that; a larger shift is a region whose colours
                          # are not a paw and its background (the demo's trial, agouti-grey-walk seed 1, frame 82: cam2's
                          # hidden hind paw's candidate moved 5 px and the paw was lost, tests/track/test_merged_paws.py)


def paw_point(labels: np.ndarray, st: SuperpixelStats, k: int, x0: int, y0: int, *, hue_tol: float = 12.0,
              radius: float = 30.0, kind: str = "tip", red_tol: float = 40.0, pixels: np.ndarray | None = None,
              tip_offset: float = 0.5, member: np.ndarray | None = None,
              recentre: bool = False, outline: list | None = None, rgb: np.ndarray | None = None,
              edge_band: int = 0) -> tuple[float, float]:
    """The paw's point (u, v) from the blob around superpixel k.

    The blob is the 4-connected region, containing superpixel k, of superpixels
    whose hue and red are close to k's, cut to ``radius`` px around k's centre
    (so a paw touching another pink thing is not merged with all of it).
    ``pixels`` ((H, W) bool, crop coordinates): the pixels coloured like the paw;
    the blob is then cut to them (a superpixel straddling the paw's outline also
    holds belt or leg pixels). kind 'centre': the blob's centroid; 'tip' (the
    paper's tracked point, labrig/track/README.md): the bottom of its outline
    below its centroid (:func:`outline_bottom`).

    ``member`` ((K,) bool): the superpixels coloured like the paw (the learned
    appearance; else hue and red near k's). ``recentre`` (the learned
    appearance): ``radius`` is the paw's length; the paw's pixels are then the
    pixel-level region of ``pixels`` holding the blob's, looked for within
    ``RECENTRE_REACH`` lengths of k, and cut to 0.6 of the length around the
    paw's centre found by a mean shift from k (compiled:
    :func:`labrig.track.paw_region.recentred`, which says why).

    ``rgb`` (the crop) and ``edge_band`` > 0, with ``recentre`` and kind 'tip': the tip's column is the
    paw's centroid column with the pixels within ``edge_band`` px of its outline weighted by how much of
    them is paw (:func:`labrig.track.paw_region.edge_centre_u`, which says why).

    ``outline`` (a diagnostic, benchmarks/blur_tip.py): with kind 'tip', the
    blob's pixels the tip was taken from, (xs, ys) in frame px, are appended.
    """
    if member is None:
        member = (hue_diff(st.h, st.h[k]) <= hue_tol) & (np.abs(st.r - st.r[k]) <= red_tol)
    member = member.copy()
    member[k] = True
    H, W = labels.shape
    cu, cv = st.u[k] - x0, st.v[k] - y0
    reach = RECENTRE_REACH * radius if recentre else radius     # room for the disc to move to the paw's centre
    bx0, bx1 = max(0, int(cu - reach)), min(W, int(cu + reach) + 1)
    by0, by1 = max(0, int(cv - reach)), min(H, int(cv + reach) + 1)
    sub = labels[by0:by1, bx0:bx1]
    if recentre:                         # the same steps compiled (labrig.track.paw_region)
        ys, xs, found = recentred(sub, member, k, pixels[by0:by1, bx0:bx1] if pixels is not None else sub == k,
                                  pixels is not None, cu - bx0, cv - by0, float(radius), RECENTRE_STEPS)
        if not found:
            return st.point(k)
        u, v = _point_of(xs + bx0, ys + by0, x0, y0, kind, tip_offset, outline)
        if rgb is not None and edge_band > 0 and kind == "tip":
            ue = edge_centre_u(np.ascontiguousarray(rgb[by0:by1, bx0:bx1], dtype=np.float64), ys, xs, edge_band,
                               EDGE_REACH, EDGE_CONTRAST)
            if ue >= 0 and abs(ue + bx0 + x0 - u) <= EDGE_MAX_SHIFT:
                u = ue + bx0 + x0
        return u, v
    mask = member[sub].astype(np.uint8)
    _, comp = cv2.connectedComponents(mask, connectivity=4)
    own = comp[sub == k]
    own = own[own > 0]
    if own.size == 0:
        return st.point(k)
    blob = comp == np.bincount(own).argmax()
    if pixels is not None:
        cut = blob & pixels[by0:by1, bx0:bx1]
        if cut.sum() >= 4:
            _, parts = cv2.connectedComponents(cut.astype(np.uint8), connectivity=4)
            sizes = np.bincount(parts[cut])
            blob = parts == int(np.argmax(sizes[1:]) + 1) if len(sizes) > 1 else cut
    ys, xs = np.nonzero(blob)
    return _point_of(xs + bx0, ys + by0, x0, y0, kind, tip_offset, outline)


def _point_of(xs: np.ndarray, ys: np.ndarray, x0: int, y0: int, kind: str, tip_offset: float,
              outline: list | None) -> tuple[float, float]:
    """The paw point (frame px) of the paw's pixels (xs, ys, crop px): their centroid or their tip."""
    if kind == "centre":
        return float(xs.mean() + x0), float(ys.mean() + y0)
    if outline is not None:
        outline.append((xs + x0, ys + y0))
    u, v = outline_bottom(xs, ys, tip_offset)
    return u + x0, v + y0


def outline_bottom(xs: np.ndarray, ys: np.ndarray, tip_offset: float) -> tuple[float, float]:
    """The tip of a blob given by its pixels: its centroid column, and the lowest row of the
    pixels within a column of it plus ``tip_offset`` (the bottom of the outline below the centre).

    (The column of the outline's bottom part alone was measured worse: a camera looking along
    the belt sees the sole's projection under the paw's centroid, not under its lowest edge.)
    """
    u = float(xs.mean())
    near = np.abs(xs - u) <= 1.0
    if not near.any():
        near = np.abs(xs - u) <= np.abs(xs - u).min()
    return u, float(ys[near].max()) + tip_offset


def paw_pixels(g: np.ndarray, h: np.ndarray, r: np.ndarray, ref: ArrayLike, hue_tol: float,
               min_red: float = 0.5) -> np.ndarray:
    """(H, W) bool: pixels with the paw's hue (within hue_tol of ref's) and at least min_red of its red.

    Hue does not change with shading, so the paw's darker outline is kept; the red
    floor drops dark pixels whose hue is noise (fur, shadow).
    """
    return (hue_diff(h, ref[1]) <= hue_tol) & (r >= min_red * float(ref[2]))
