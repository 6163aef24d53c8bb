"""The paw's edge pixels mixed with the belt: the tip's column under exposure blur (issue 12, part 2).

Why this module exists: under exposure blur a moving paw's outline is a ramp of
pixels mixed with what lies around it. Behind the paw lies its leg, in front of
it the belt. A mix of the paw's pink with brown or black fur is close to a
shaded paw, so the shade-tolerant pixel test (labrig.track.shade) keeps the
leg-side ramp down to ~a third of paw in it; a mix with a green or blue belt
leaves the paw's colour at once and is cut at ~two thirds. The outline then
reaches further back than forward, and its centroid column (the tip's,
labrig.track.features.outline_bottom) lies behind the true tip: on the tuning
family brown-blue-blur (seed 1, detection at the true tip) -0.37 px along travel
on every camera-paw, 0 px on the same frames rendered sharp.

:func:`belt_mix` finds the pixels that are a mix of the paw (any shading) and
the window's belt with at least ``MIX_MIN_SHARE`` of paw: the tip's column is
then taken over the outline plus the mixed pixels beside it, so the belt side's
ramp is cut at about the leg side's share.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from labrig.track.appearance import Appearance

MIX_MIN_SHARE = 0.4       # a belt-mixed pixel counts for the tip's column with at least this share of paw in it
MIX_MAX_SHARE = 0.9       # ... and at most this (a whole paw pixel outside the outline is another paw's, or cut)
MIX_RESIDUAL_DN = 10.0    # ... and when paw + belt explain its colour to this (RMS per channel, DN)
MIX_MIN_SHADE = 0.45      # ... and its paw part is lit at least this much (a shadow on the belt, or a brown leg's
#                           edge on the belt, is a belt mix with a dark 'paw' part)
MIX_MIN_CONTRAST = 40.0   # the belt lies at least this far (DN) off the plane of the paw's colour and grey, else no
#                           mixing test: a paw mixed with black, grey, white or brown fur is near that plane, and a
#                           belt near it (grey, dark) cannot tell a belt mix from a fur mix
REACH_PX = 6              # mixed pixels are looked for up to this far beside a row's paw pixels (features.MIX_REACH)
BELT_ROWS = 0.25          # the belt's colour: the median of the non-paw pixels in the window's bottom quarter
BELT_STEP = 4             # ... every this many of them


def paw_rgb(appearance: Appearance) -> np.ndarray:
    """The paw's mean colour as RGB (the appearance's colour space is (r - g, g - b, brightness))."""
    rg, gb, v = appearance.mean
    g = v - (rg - gb) / 3.0
    return np.array([g + rg, g, g - gb])


class BeltMix:
    """The paw-belt mixing test of one window, computed on demand for the boxes asked for (module docstring)."""

    def __init__(self, paw: np.ndarray, belt: np.ndarray, r: np.ndarray, g: np.ndarray, b: np.ndarray,
                 paw_px: np.ndarray):
        self.paw, self.belt = paw.astype(np.float64), belt.astype(np.float64)
        M = np.stack([paw, belt], 1)                                               # x = alpha paw + beta belt
        self.P = np.linalg.solve(M.T @ M, M.T)                                     # least squares
        self.r, self.g, self.b = r, g, b
        rows, cols = np.flatnonzero(paw_px.any(1)), np.flatnonzero(paw_px.any(0))
        W = paw_px.shape[1]                          # only beside the paw pixels: their rows, and columns within reach
        self.limits = (int(rows[0]), int(rows[-1]) + 1, max(0, int(cols[0]) - REACH_PX),
                       min(W, int(cols[-1]) + REACH_PX + 1)) if rows.size else (0, 0, 0, 0)
        self.shape = paw_px.shape

    def mask(self, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
        """(y1 - y0, x1 - x0) bool: the box's pixels that are the paw mixed with the belt."""
        out = np.zeros((y1 - y0, x1 - x0), bool)
        ly0, ly1, lx0, lx1 = self.limits
        ya, yb, xa, xb = max(y0, ly0), min(y1, ly1), max(x0, lx0), min(x1, lx1)
        if ya >= yb or xa >= xb:
            return out
        out[ya - y0:yb - y0, xa - x0:xb - x0] = _mix_test(self.r, self.g, self.b, ya, yb, xa, xb, self.P,
                                                          self.paw, self.belt, MIX_MIN_SHARE, MIX_MAX_SHARE,
                                                          MIX_MIN_SHADE, 3.0 * MIX_RESIDUAL_DN ** 2)
        return out

    def full(self) -> np.ndarray:
        return self.mask(0, self.shape[0], 0, self.shape[1])


@njit(cache=True)
def _mix_test(r: np.ndarray, g: np.ndarray, b: np.ndarray, y0: int, y1: int, x0: int, x1: int, P: np.ndarray,
              paw: np.ndarray, belt: np.ndarray, min_share: float, max_share: float, min_shade: float,
              max_sq: float) -> np.ndarray:
    """The box's pixels that paw + belt explain (squared residual <= max_sq) with a paw share in
    [min_share, max_share], its paw part lit at least min_shade."""
    out = np.zeros((y1 - y0, x1 - x0), np.bool_)
    for y in range(y0, y1):
        for x in range(x0, x1):
            R, G, B = float(r[y, x]), float(g[y, x]), float(b[y, x])
            alpha = P[0, 0] * R + P[0, 1] * G + P[0, 2] * B
            beta = P[1, 0] * R + P[1, 1] * G + P[1, 2] * B
            e0 = R - alpha * paw[0] - beta * belt[0]
            e1 = G - alpha * paw[1] - beta * belt[1]
            e2 = B - alpha * paw[2] - beta * belt[2]
            share = 1.0 - beta
            out[y - y0, x - x0] = (min_share <= share <= max_share and beta >= -0.1 and alpha >= min_shade * share
                                   and e0 * e0 + e1 * e1 + e2 * e2 <= max_sq)
    return out


@njit(cache=True)
def _belt_colour(r: np.ndarray, g: np.ndarray, b: np.ndarray, paw_px: np.ndarray, row0: int, step: int,
                 min_n: int) -> np.ndarray | None:
    """The median (r, g, b) of every ``step``-th non-paw pixel (row by row) from ``row0`` down; None when fewer
    than ``min_n`` pixels are not paw."""
    H, W = paw_px.shape
    buf = np.empty((3, ((H - row0) * W) // step + 1))
    n, k = 0, 0
    for y in range(row0, H):
        for x in range(W):
            if not paw_px[y, x]:
                if n % step == 0:
                    buf[0, k] = r[y, x]; buf[1, k] = g[y, x]; buf[2, k] = b[y, x]
                    k += 1
                n += 1
    if n < min_n:
        return None
    return np.array([np.median(buf[0, :k]), np.median(buf[1, :k]), np.median(buf[2, :k])])


def belt_mix(appearance: Appearance, r: np.ndarray, g: np.ndarray, b: np.ndarray, paw_px: np.ndarray
             ) -> BeltMix | None:
    """The window's paw-belt mixing test (:class:`BeltMix`); None when the window shows no belt to tell (too few
    non-paw pixels in its bottom rows, or a belt near the plane of the paw's colour and grey)."""
    H = r.shape[0]
    belt = _belt_colour(r, g, b, paw_px, int(H * (1.0 - BELT_ROWS)), BELT_STEP, 20)
    if belt is None:
        return None
    paw = paw_rgb(appearance)
    normal = np.cross(paw, np.ones(3))
    if abs(float(belt @ normal)) < MIX_MIN_CONTRAST * float(np.linalg.norm(normal)):
        return None
    return BeltMix(paw, belt, r, g, b, paw_px)
