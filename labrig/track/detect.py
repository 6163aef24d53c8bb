"""One detection: sub-image around a prediction -> median filter -> superpixels -> Eq. 3 -> fusion -> best candidates.

This is the per-camera, per-paw, per-frame step of Algorithm 3 (lines 12-20).
Candidates are also gated by labrig, so the background never wins just by
being the least bad superpixel: with the trial's learned appearance
(labrig.track.appearance, the default) a candidate's mean colour must be
within the learned ``superpixel_max`` of the paw's colour model, and the
paw's pixels (its tip's outline) are those within ``pixel_max``; with
``appearance='fixed'`` its hue, red and green must be within ``hue_tol`` /
``red_tol`` / ``green_tol`` of the paw's initial colour. Candidates must lie
within ``gate_px`` of the prediction.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from labrig.track import features as ft
from labrig.track.appearance import Appearance
from labrig.track.click import read_click
from labrig.track.fusion import best_candidates, fuse

if TYPE_CHECKING:
    from labrig.track.params import TrackParams
    from labrig.track.superpixels import NumbaSlic, SkimageSlic
    Superpixels = NumbaSlic | SkimageSlic

CropFn = Callable[[int, int, int, int], "np.ndarray | None"]


@dataclasses.dataclass
class Candidates:
    uv: np.ndarray       # (n, 2) paw-tip points in frame pixels, best first
    score: np.ndarray    # (n,) fusion scores (lower = better)
    colour: np.ndarray   # (n, 3) (g, h, r) means of the candidate superpixels

    @property
    def n(self) -> int:
        return self.uv.shape[0]


EMPTY = Candidates(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 3)))


def detect(crop_fn: CropFn, center: ArrayLike, ref0: Sequence[float], prev: Sequence[float],
           weights: Sequence[float], *, params: TrackParams, superpixels: Superpixels, size: tuple[int, int],
           forward: float, n_segments: int, widen: float = 1.0, appearance: Appearance | None = None,
           cam: int = 0, avoid: np.ndarray | None = None, outlines: list | None = None) -> Candidates | None:
    """Candidates for one paw in one camera, or None when the frame is missing / window off-image.

    crop_fn(x0, y0, x1, y1) -> RGB crop or None; center: predicted (u, v);
    forward: +1 when the animal runs towards +u in this camera, -1 otherwise
    (the F7 corner B is the sub-image's bottom corner at the animal's rear).
    widen: the window and the gate scaled by this (a lost paw is searched for wider).
    appearance: the trial's learned colour model (None: the fixed tolerances); cam: this camera's index.
    avoid: (m, 2) frame px of other paws' tips (the far side's, seen under the body): a candidate's paw pixels
    nearer one of them than the candidate superpixel's centre are not its own (two touching paws' merged blob).
    outlines: each candidate's tip pixels (xs, ys), frame px, are appended to it (features.paw_point's outline).
    """
    win = ft.crop_window(center, (int(params.window_x * widen), int(params.window_y * widen)), size)
    if win is None:
        return EMPTY
    x0, y0, x1, y1 = win
    rgb = crop_fn(x0, y0, x1, y1)
    if rgb is None:
        return None
    g, h, r, b = ft.channels_b(rgb, params.median_ksize)
    labels = superpixels.segment(rgb, n_segments, params.compactness, params.sigma)
    st = ft.superpixel_stats(labels, g, h, r, x0, y0, blue=b if appearance is not None else None)
    corner = (x0 if forward > 0 else x1 - 1, y1 - 1)
    F = ft.eq3_features(st, ref0, prev, corner, center)
    scales = appearance.feature_scales(params.colour_norm) if appearance is not None and params.colour_norm else None
    score = fuse(F, weights, scales)
    near = np.hypot(st.u - center[0], st.vmax - center[1]) <= params.gate_px * widen
    paw_px = appearance.pixels(r, g, b) if appearance is not None else None
    if appearance is not None:
        assert st.b is not None and paw_px is not None
        member = appearance.distance(st.r, st.g, st.b) <= appearance.superpixel_max
        if params.paw_share_min > 0:
            share = np.bincount(labels.ravel(), weights=paw_px.ravel(), minlength=st.count.size)[:st.count.size]
            member &= share >= params.paw_share_min * np.maximum(st.count, 1)
        ok = member & near
    else:
        member = None
        ok = (ft.hue_diff(st.h, ref0[1]) <= params.hue_tol) & \
             (np.abs(st.r - ref0[2]) <= params.red_tol) & (np.abs(st.g - ref0[0]) <= params.green_tol) & near
    if not ok.any():
        return EMPTY
    idx = np.flatnonzero(ok)
    best = idx[best_candidates(score[idx], params.n_best)]
    pixels = None
    if params.paw_point == "tip":
        pixels = paw_px if paw_px is not None else \
            ft.paw_pixels(g, h, r, ref0, params.tip_hue_tol, params.tip_min_red)
    radius = appearance.length(cam) if appearance is not None else params.tip_radius
    kw = dict(hue_tol=params.tip_hue_tol, radius=radius, kind=params.paw_point, tip_offset=params.tip_offset_px,
              member=member, recentre=appearance is not None, outline=outlines,
              rgb=rgb, edge_band=params.edge_band_px)
    uv = np.array([_split_tip(labels, st, int(k), x0, y0, pixels, _near(avoid, st, int(k), radius), kw)
                   for k in best])
    colour = np.column_stack([st.g[best], st.h[best], st.r[best]])
    return Candidates(uv, score[best], colour)


FAR_LIFT = 0.3           # a far paw's centre: this many paw lengths above its tip (labrig.track.detect._split_tip)


def _split_tip(labels: np.ndarray, st: ft.SuperpixelStats, k: int, x0: int, y0: int, pixels: np.ndarray | None,
               near: np.ndarray | None, kw: dict) -> tuple[float, float]:
    """Superpixel k's paw point, its paw pixels split from those of the far paws whose tips are ``near``.

    A paw pixel is the far paw's when it is nearer the far paw's centre than the candidate paw's centre
    (and not below the far tip). The candidate's centre: that of its pixels nearer its superpixel's
    centre than the far tip; the far paw's centre: ``FAR_LIFT`` paw lengths above its tip. (Session 11
    split at the far tip against superpixel k's centre: a superpixel at the paw's front end and a far tip
    beside the paw's back took the back off a paw that was not merged, and its tip moved forward: tuning
    brown-grey-gallop seed 1, cam3's front paw, +1.2 px along travel on 99 of 261 detected frames.)
    Tuning, 300 frames, minor errors / worst paw bias, before -> after (the gap redraw of
    labrig.track.gaps on in both): agouti-green-gallop s1-3 7 / 0.66, 2 / 0.94, 21 / 1.32 -> 9 / 0.70,
    4 / 0.97, 4 / 1.21; brown-grey-gallop s1-3 11 / 1.26, 0 / 0.68, 10 / 1.48 -> 5 / 1.08, 1 / 0.69,
    4 / 1.46; brown-green-trot, white-grey-fast, black-green-walk, brown-dark-trot s1-2 x 200 frames:
    34 -> 34 minor errors, 2D medians within 0.02 px.
    """
    own = _own_pixels(pixels, (float(st.u[k]), float(st.v[k])), x0, y0, near)
    if own is not pixels and own is not None:
        centre = ft.paw_point(labels, st, k, x0, y0, pixels=own, **{**kw, "kind": "centre"})
        own = _own_pixels(pixels, centre, x0, y0, near, lift=FAR_LIFT * float(kw["radius"]))
    return ft.paw_point(labels, st, k, x0, y0, pixels=own, **kw)


def _near(avoid: np.ndarray | None, st: ft.SuperpixelStats, k: int, reach: float) -> np.ndarray | None:
    """The ``avoid`` points (other paws' tips) within ``reach`` (the paw's length) of superpixel k: a paw
    farther away than that cannot be merged with k's paw, and cutting toward it only moved a right tip
    (labrig demo's trial, frame 82: a far tip 43 px away took 6.6 px off the hind paw's tip)."""
    if avoid is None or not len(avoid):
        return None
    a = np.asarray(avoid, float)
    keep = np.hypot(a[:, 0] - st.u[k], a[:, 1] - st.v[k]) <= reach
    return a[keep] if keep.any() else None


def _far_d2(shape: tuple[int, int], x0: int, y0: int, avoid: np.ndarray | None,
            lift: float = 0.0) -> np.ndarray | None:
    """(H, W) squared px distance of each window pixel to the nearest ``avoid`` point (another paw's tip),
    raised by ``lift`` px, that it is not below (a paw's pixels are at or above its tip); inf elsewhere.
    None: nothing to avoid."""
    if avoid is None or not len(avoid):
        return None
    H, W = shape
    xs = np.arange(W, dtype=np.float32) + x0
    ys = np.arange(H, dtype=np.float32) + y0
    out = np.full(shape, np.inf, np.float32)
    for au, av in avoid:
        if not (x0 - W <= au <= x0 + 2 * W and y0 - H <= av <= y0 + 2 * H):
            continue                                         # far from the window: none of its pixels
        d2 = (xs[None, :] - au) ** 2 + (ys[:, None] - (av - lift)) ** 2
        out = np.minimum(out, np.where(ys[:, None] <= av + 1.0, d2, np.inf))
    return out if np.isfinite(out).any() else None


def _own_pixels(pixels: np.ndarray | None, ref: tuple[float, float], x0: int, y0: int,
                avoid: np.ndarray | None, lift: float = 0.0) -> np.ndarray | None:
    """``pixels`` without those nearer another paw's tip (``avoid``, raised by ``lift`` px; not below the
    tip) than the point ``ref`` (frame px); ``pixels`` itself when nothing is to be avoided."""
    if pixels is None:
        return pixels
    far_d2 = _far_d2(pixels.shape, x0, y0, avoid, lift)
    if far_d2 is None:
        return pixels
    H, W = pixels.shape
    d_k = (np.arange(W, dtype=np.float32)[None, :] + (x0 - ref[0])) ** 2 + \
        (np.arange(H, dtype=np.float32)[:, None] + (y0 - ref[1])) ** 2
    return pixels & ~(far_d2 < d_k)


def reference_colour(crop_fn: CropFn, xy: ArrayLike, *, params: TrackParams, size: tuple[int, int],
                     snap: bool, cam: int = 0, samples: list | None = None
                     ) -> tuple[tuple[float, float, float] | None, tuple[float, float]]:
    """(g, h, r) of the clicked paw's own pixels, and the click (refined toward its tip if asked).

    The click is a fact (labrig.track.click): a refinement moves it at most
    ``snap_max_px`` toward the tip, inside the clicked paw's pixels.
    ``samples``: with the learned appearance, the click's colour sample is appended to it.
    """
    win = ft.crop_window(xy, (params.window_x, params.window_y), size)
    if win is None:
        return None, (float(xy[0]), float(xy[1]))
    x0, y0, x1, y1 = win
    rgb = crop_fn(x0, y0, x1, y1)
    if rgb is None:
        return None, (float(xy[0]), float(xy[1]))
    got = read_click(rgb, (x0, y0), xy, median_ksize=params.median_ksize, hue_tol=params.tip_hue_tol,
                     min_red=params.tip_min_red, refine=snap, max_px=params.snap_max_px, on_tip_px=params.snap_on_tip_px,
                     tip_offset=params.tip_offset_px, learned=params.appearance == "learned", cam=cam)
    if samples is not None and got.sample is not None:
        samples.append(got.sample)
    return got.colour, got.point
