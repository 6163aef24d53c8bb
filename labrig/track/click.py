"""A user's click (an init point or a correction) as a fact: its colour, and at most a small refinement.

The click is where the user says the paw tip is. The tracker keeps it there;
the only change allowed (``read_click`` with ``refine``, on when
``TrackParams.snap``) moves it toward the tip of the paw it is on, inside that
paw's own pixels, by at most ``max_px``, and not at all when it is within
``on_tip_px`` of the tip already. The paw's pixels are the 4-connected region,
containing the clicked pixel, of pixels with the paw's hue and enough of its
red (labrig.track.features.paw_pixels): a dark leg or another blob next to the
paw is never part of it, so a click next to the leg stays on the paw.

The paw's colour is taken from the pinkest pixel within ``SEED_PX`` of the
click (red minus green: paws are pink or pale, fur, legs and belts are not; a
click on the paw's outline may sit on a pixel blended with the leg), and the
reference colour (``ClickedPaw.colour``) is the mean colour of the region: a
superpixel under a click on the paw's edge may be half leg, the paw's own
pixels are not.
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from numpy.typing import ArrayLike

from labrig.track import appearance as ap
from labrig.track import features as ft

SEED_PX = 2             # the paw's colour is looked for this near the click


@dataclasses.dataclass(frozen=True)
class ClickedPaw:
    colour: tuple[float, float, float]   # (green, hue, red) mean of the paw's pixels
    point: tuple[float, float]           # the click, or its refinement (frame pixels)
    tip: tuple[float, float]             # the paw region's tip (frame pixels)
    n_pixels: int                        # size of the paw region
    on_paw: bool                         # the clicked pixel is one of the region's
    sample: ap.ClickSample | None = None  # the region's and its surroundings' colours (learned appearance)


def region_tip(mask: np.ndarray, tip_offset: float) -> tuple[float, float]:
    """The tip of a region (labrig.track.features.outline_bottom)."""
    ys, xs = np.nonzero(mask)
    return ft.outline_bottom(xs, ys, tip_offset)


def read_click(rgb: np.ndarray, origin: tuple[int, int], xy: ArrayLike, *, median_ksize: int, hue_tol: float,
               min_red: float, refine: bool, max_px: float, on_tip_px: float, tip_offset: float,
               learned: bool = False, cam: int = 0) -> ClickedPaw:
    """The clicked paw in an RGB crop whose upper-left frame pixel is ``origin``.

    ``learned``: the paw's region is grown by the colour statistics of the
    region itself (labrig.track.appearance.click_region) instead of the fixed
    ``hue_tol`` / ``min_red``, and the click's sample for learning the trial's
    appearance is kept (camera index ``cam``).
    """
    g, h, r, b = ft.channels_b(rgb, median_ksize)
    x0, y0 = origin
    H, W = g.shape
    u, v = float(xy[0]), float(xy[1])
    px = min(max(int(round(u)) - x0, 0), W - 1)
    py = min(max(int(round(v)) - y0, 0), H - 1)
    up = SEED_PX + (2 if learned else 0)       # a click on the tip sits at the paw's bottom edge: look above it
    ya, yb, xa, xb = max(0, py - up), min(H, py + SEED_PX + 1), max(0, px - SEED_PX), min(W, px + SEED_PX + 1)
    pink = r[ya:yb, xa:xb] - g[ya:yb, xa:xb]
    sy, sx = np.unravel_index(int(np.argmax(pink)), pink.shape)
    sy, sx = sy + ya, sx + xa
    seed = (float(g[sy, sx]), float(h[sy, sx]), float(r[sy, sx]))
    smp = None
    if learned:
        x = ap.colour_space(r, g, b)
        mask = ap.click_region(x, (int(sy), int(sx)))
        smp = ap.sample(x, mask, cam)
    else:
        ok = ft.paw_pixels(g, h, r, seed, hue_tol, min_red).astype(np.uint8)
        ok[sy, sx] = 1
        _, comp = cv2.connectedComponents(ok, connectivity=4)
        mask = comp == comp[sy, sx]
    ang = h[mask].astype(np.float64) * (2 * np.pi / ft.HUE_PERIOD)
    hue = float((np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()) * ft.HUE_PERIOD / (2 * np.pi)) % ft.HUE_PERIOD)
    colour = (float(g[mask].mean()), hue, float(r[mask].mean()))
    tu, tv = region_tip(mask, tip_offset)
    tip = (tu + x0, tv + y0)
    on_paw = bool(mask[py, px])
    point = (u, v)
    if refine and on_paw:
        point = _toward(mask, origin, point, tip, max_px, on_tip_px, tip_offset)
    return ClickedPaw(colour, point, tip, int(mask.sum()), on_paw, smp)


def _toward(mask: np.ndarray, origin: tuple[int, int], click: tuple[float, float], tip: tuple[float, float],
            max_px: float, on_tip_px: float, tip_offset: float) -> tuple[float, float]:
    """The click moved toward the tip by at most max_px, staying on the region's pixels; unchanged when on it."""
    d = np.subtract(tip, click)
    dist = float(np.hypot(*d))
    if dist <= on_tip_px or max_px <= 0:
        return click
    step = min(dist, max_px)
    H, W = mask.shape
    for s in np.linspace(step, 0.0, 8, endpoint=False):
        q = np.add(click, d / dist * s)
        # the point's pixel must be the paw's own (the tip itself lies tip_offset below its lowest pixel)
        ix = int(round(q[0])) - origin[0]
        iy = int(round(min(q[1], tip[1] - tip_offset))) - origin[1]
        if 0 <= ix < W and 0 <= iy < H and mask[iy, ix]:
            return float(q[0]), float(q[1])
    return click
