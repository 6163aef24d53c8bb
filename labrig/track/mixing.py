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


def belt_mix(appearance: Appearance, r: np.ndarray, g: np.ndarray, b: np.ndarray, paw_px: np.ndarray
             ) -> np.ndarray | None:
    """(H, W) bool: the window's pixels that are the paw mixed with the belt (module docstring); None when the
    window shows no belt to tell (too few non-paw pixels in its bottom rows, or a belt like the paw)."""
    H = r.shape[0]
    low = slice(int(H * (1.0 - BELT_ROWS)), H)
    bg = ~paw_px[low]
    if bg.sum() < 20:
        return None
    belt = np.array([float(np.median(c[low][bg][::BELT_STEP])) for c in (r, g, b)])
    paw = paw_rgb(appearance)
    normal = np.cross(paw, np.ones(3))
    if abs(float(belt @ normal)) < MIX_MIN_CONTRAST * float(np.linalg.norm(normal)):
        return None
    rows, cols = np.flatnonzero(paw_px.any(1)), np.flatnonzero(paw_px.any(0))
    out = np.zeros(paw_px.shape, bool)
    if not rows.size:
        return out
    W = paw_px.shape[1]                                            # only beside the paw pixels: their rows, and
    c0, c1 = max(0, int(cols[0]) - REACH_PX), min(W, int(cols[-1]) + REACH_PX + 1)   # columns within reach
    box = (slice(int(rows[0]), int(rows[-1]) + 1), slice(c0, c1))
    M = np.stack([paw, belt], 1)                                   # x = alpha paw + beta belt
    P = np.linalg.pinv(M).astype(np.float32)                       # (2, 3)
    r = np.asarray(r[box], np.float32); g = np.asarray(g[box], np.float32); b = np.asarray(b[box], np.float32)
    alpha = P[0, 0] * r + P[0, 1] * g + P[0, 2] * b
    beta = P[1, 0] * r + P[1, 1] * g + P[1, 2] * b
    p32, b32 = paw.astype(np.float32), belt.astype(np.float32)
    e0 = r - alpha * p32[0] - beta * b32[0]
    e1 = g - alpha * p32[1] - beta * b32[1]
    e2 = b - alpha * p32[2] - beta * b32[2]
    ok = e0 * e0 + e1 * e1 + e2 * e2 <= np.float32(3.0 * MIX_RESIDUAL_DN ** 2)
    share = 1.0 - beta                                             # the paw's share (alpha = share x its shading)
    out[box] = (share >= MIX_MIN_SHARE) & (share <= MIX_MAX_SHARE) & (beta >= -0.1) & (alpha >= MIX_MIN_SHADE * share) & ok
    return out
