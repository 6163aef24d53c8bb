"""The paw's own pixels around a chosen superpixel, with the learned appearance (features.paw_point's
``recentre``), compiled with numba.

The steps are those of the numpy version it replaced (kept as the reference in
tests/track/test_paw_region.py): the superpixel blob holding superpixel k, the pixel-level region of paw-coloured pixels
holding most of it, then a mean shift to the paw's centre and the cut to 0.6 of its length. In numpy they
took 30% of the tracker's time (profile, session 17, black-green-walk s1: 2.9 of 9.8 s over 109 frames),
because each of their ~40 numpy calls runs on a window of a few thousand pixels, where a call's overhead is
the cost. Same pixels as the numpy steps, bit for bit: connected components are labelled in raster order of
each component's first pixel (as OpenCV labels them), so a tie between two regions goes the same way, and the
means are of integer coordinates, exact in any order of summation.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
from numba import njit


@njit(cache=True)
def label4(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """(H, W) int32 labels of mask's 4-connected regions (0 outside them), numbered 1.. in raster order of
    each region's first pixel; and their number."""
    H, W = mask.shape
    lab = np.zeros((H, W), np.int32)
    stack = np.empty(H * W, np.int64)
    n = 0
    for y in range(H):
        for x in range(W):
            if not mask[y, x] or lab[y, x] != 0:
                continue
            n += 1
            lab[y, x] = n
            stack[0] = y * W + x
            top = 1
            while top > 0:
                top -= 1
                yy = stack[top] // W
                xx = stack[top] - yy * W
                if yy > 0 and mask[yy - 1, xx] and lab[yy - 1, xx] == 0:
                    lab[yy - 1, xx] = n
                    stack[top] = (yy - 1) * W + xx
                    top += 1
                if yy + 1 < H and mask[yy + 1, xx] and lab[yy + 1, xx] == 0:
                    lab[yy + 1, xx] = n
                    stack[top] = (yy + 1) * W + xx
                    top += 1
                if xx > 0 and mask[yy, xx - 1] and lab[yy, xx - 1] == 0:
                    lab[yy, xx - 1] = n
                    stack[top] = yy * W + xx - 1
                    top += 1
                if xx + 1 < W and mask[yy, xx + 1] and lab[yy, xx + 1] == 0:
                    lab[yy, xx + 1] = n
                    stack[top] = yy * W + xx + 1
                    top += 1
    return lab, n


@njit(cache=True)
def _first_max(score: np.ndarray) -> int:
    best, top = 0, score[0]
    for i in range(1, score.size):
        if score[i] > top:
            best, top = i, score[i]
    return best


@njit(cache=True)
def recentred(sub: np.ndarray, member: np.ndarray, k: int, pixels: np.ndarray, use_pixels: bool,
              start_u: float, start_v: float, radius: float, steps: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """(ys, xs) window px of superpixel k's paw, and whether k lies in a blob at all.

    Pixel by pixel, not superpixel by superpixel: a superpixel of the paw's shaded end, whose mean is too
    dark to be a candidate, still holds paw pixels, and a blob cut to candidate superpixels lost that end
    (the tip pulled toward the light). The mean shift moves a disc of the paw's length from k (maybe at one
    end of the paw) to the centroid of the pixels inside it; the cut to 0.6 of the length around that centre
    keeps the pixels of the paw alone, however far from its centre k lay and however short the learned
    length (the disc holds the whole paw when the length is at least half the paw's; a cut around k alone
    dropped the paw's far end and pulled the tip toward k).

    sub: (H, W) superpixel labels of the window; member: (K,) bool, the superpixels coloured like the paw
    (k counted in); pixels: (H, W) bool, the paw-coloured pixels (used when ``use_pixels``); start: k's centre
    in window px; radius: the paw's length; steps: the mean shift's most steps."""
    H, W = sub.shape
    mask = np.zeros((H, W), np.bool_)
    for y in range(H):
        for x in range(W):
            mask[y, x] = member[sub[y, x]]
    comp, n = label4(mask)
    on_k = np.zeros(n + 1, np.int64)
    for y in range(H):
        for x in range(W):
            if sub[y, x] == k and comp[y, x] > 0:
                on_k[comp[y, x]] += 1
    blob_id = _first_max(on_k)
    if on_k[blob_id] == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), False
    region = comp == blob_id
    if use_pixels:
        cut = 0
        for y in range(H):
            for x in range(W):
                if region[y, x] and pixels[y, x]:
                    cut += 1
        if cut >= 4:                     # the region of paw-coloured pixels holding most of the blob's
            parts, m = label4(pixels)
            score = np.zeros(m + 1, np.int64)
            for y in range(H):
                for x in range(W):
                    if region[y, x] and pixels[y, x]:
                        score[parts[y, x]] += 1 + (cut + 1) * (sub[y, x] == k)
            score[0] = 0
            region = parts == _first_max(score)
    ys, xs = np.nonzero(region)
    if ys.size == 0:
        return ys.astype(np.int64), xs.astype(np.int64), True
    cu, cv = start_u, start_v
    for _ in range(steps):               # mean shift of a disc of the paw's length to its centre
        su, sv, cnt = 0, 0, 0
        for i in range(xs.size):
            if math.hypot(xs[i] - cu, ys[i] - cv) <= radius:
                su += xs[i]
                sv += ys[i]
                cnt += 1
        if cnt == 0:
            break
        nu, nv = su / cnt, sv / cnt
        done = math.hypot(nu - cu, nv - cv) < 0.25
        cu, cv = nu, nv
        if done:
            break
    near = np.zeros(xs.size, np.bool_)
    for i in range(xs.size):
        near[i] = math.hypot(xs[i] - cu, ys[i] - cv) <= 0.6 * radius
    if near.sum() >= 4:
        return ys[near].astype(np.int64), xs[near].astype(np.int64), True
    return ys.astype(np.int64), xs.astype(np.int64), True


def edge_centre_u(rgb: np.ndarray, ys: np.ndarray, xs: np.ndarray, band: int, reach: int,
                  min_contrast: float) -> float:
    """The paw's centroid column with the pixels near its outline weighted by how much of them is paw.

    A pixel near the paw's outline is a blend of paw and what lies beside it (over several px when the
    paw is blurred). The colour test takes a blend with something dark (fur, a leg) as shaded paw, and a
    blend with a bright belt as not paw, so the outline ends farther out on a dark side than on a light
    one and the centroid moves toward the dark side (tuning brown-blue-blur s1: front paws 0.6-1.0 px
    behind the tip in every camera, the leg behind them). Here each pixel within ``band`` px of the
    region's border, inside or out, gets its paw share alpha = (x - bg).(p - bg) / |p - bg|^2, p and bg
    the mean colours of the region's pixels and of the outside pixels beyond the band, within ``reach`` px
    past it; where p and bg differ by less than ``min_contrast`` (RGB) the pixel is counted as the colour
    test had it. Returns -1 for an empty region.

    Tuning families, seeds 1-2 x 200 frames (session 17), band 0 -> 1 -> 2: minor errors 34 -> 33 -> 34,
    corrections 2 -> 2 -> 0; brown-blue-blur s1's worst paw bias where seen 0.94 -> 0.83 -> 0.75 px and 2D
    median 0.74 -> 0.63 -> 0.58; band 1 lowered or kept the 2D median of 17 of 18 trials (white-grey-fast s2
    1.06 -> 1.09), band 2 raised black-grey-blur s2's 0.63 -> 0.88 (bias 0.68 -> 0.78): band 1 is the
    default. It costs ~7% of the tracker's speed."""
    inr = np.zeros(rgb.shape[:2], np.uint8)
    inr[ys, xs] = 1
    # each pixel's city-block distance to the other side of the region's border (1 on the border, either side)
    d = np.where(inr > 0, cv2.distanceTransform(inr, cv2.DIST_L1, 3),
                 cv2.distanceTransform(1 - inr, cv2.DIST_L1, 3)).astype(np.int64)
    return _edge_centre(rgb, inr > 0, d, band, reach, min_contrast)


@njit(cache=True)
def _edge_centre(rgb: np.ndarray, inr: np.ndarray, d: np.ndarray, band: int, reach: int,
                 min_contrast: float) -> float:
    """edge_centre_u's weighted centroid column, given the region ``inr`` and the border distance ``d``."""
    H, W = rgb.shape[:2]
    w = band + reach
    sw, su = 0.0, 0.0
    for y in range(H):
        for x in range(W):
            if d[y, x] > band:
                if inr[y, x]:
                    sw += 1.0
                    su += x
                continue
            p = np.zeros(3); bg = np.zeros(3); n_p, n_b = 0, 0
            for yy in range(max(0, y - w), min(H, y + w + 1)):
                for xx in range(max(0, x - w), min(W, x + w + 1)):
                    if d[yy, xx] <= band or d[yy, xx] > w:
                        continue
                    if inr[yy, xx]:
                        for j in range(3):
                            p[j] += rgb[yy, xx, j]
                        n_p += 1
                    else:
                        for j in range(3):
                            bg[j] += rgb[yy, xx, j]
                        n_b += 1
            a = 1.0 if inr[y, x] else 0.0
            if n_p > 0 and n_b > 0:
                num, den = 0.0, 0.0
                for j in range(3):
                    pj, bj = p[j] / n_p, bg[j] / n_b
                    num += (rgb[y, x, j] - bj) * (pj - bj)
                    den += (pj - bj) * (pj - bj)
                if den >= min_contrast * min_contrast:
                    a = min(1.0, max(0.0, num / den))
            sw += a
            su += a * x
    return su / sw if sw > 0 else -1.0
