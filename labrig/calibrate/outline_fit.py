"""Fitting a ball's outline circle: edges on rays from a centre, a robust circle fit, again.

Why this module exists: the ball finder (labrig.calibrate.ball_finder) needs the circle a
ball's outline makes near a start (a Hough peak, the guess, or a consensus circle), by the
outline alone so that shading inside the ball does not move it:

* **Edge points** (:func:`ray_edges`): rays every few degrees from the current centre; on each
  ray the strongest colour change near the expected radius, located sub-pixel.
* **Circle** (:func:`fit_outline`): a Tukey-weighted geometric circle fit to those edges, then
  rays again from its centre, until it stays. Two weightings share the routine: a *free* fit
  (cut-off 4.685 robust SDs of the edges' own scatter) from a start whose radius is only the
  expected one, and a *held* fit (a fixed cut-off about the current circle) from a consensus
  circle (labrig.calibrate.circles), where an arc pulled 3-7 px out on a 25 px ball lies inside
  the free fit's cut-off (the arc itself widens the scatter) and would pull it back onto it.
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from labrig.calibrate.circles import consensus_circle, fit_circle

SMOOTH_MAX_PX = 0.5         # the rays' image smoothing at most (ray_smoothing)
CLIMB_PX = 0.6              # how far (px) an edge is climbed to its peak at most
FIT_ROUNDS = 6              # rays re-cast from the new centre at most this often
CONSENSUS_TOL = 0.04        # a ray's edge is on a candidate circle within max(0.5 px, 4% radius)
RADIUS_BAND = 0.15          # candidate (consensus) circles within 15% of the expected radius


@dataclasses.dataclass(frozen=True)
class Search:
    """What every fit in one ball's window shares."""
    sm: np.ndarray            # (h, w, 3) float32: the smoothed window the rays read
    r: float                  # the expected radius (px)
    n_rays: int
    radius_sd: float          # how well r is known (relative): each ray's edge search prefers that band
    outer: float              # > 0: a ray's edge is its outermost peak of >= outer of its strongest
    g: np.ndarray             # (2,) the guess (window px)
    reach: float              # a fit's centre must stay within this of g (px)


@dataclasses.dataclass
class Fit:
    c: np.ndarray             # (2,) window px
    rr: float
    ang: np.ndarray           # (n,) ray angles
    p: np.ndarray             # (n, 2) ray edges (window px; rows of ~ok are junk)
    ok: np.ndarray            # (n,) ray has an edge
    res: np.ndarray           # (n,) edge distance to the circle (inf where ~ok)
    inl: np.ndarray           # (n,) ray on the outline (the robust fit's own tolerance)
    strength: np.ndarray      # (n,)


def ray_edges(sm: np.ndarray, c, r: float, n_rays: int, radius_sd: float = 0.3, outer: float = 0.0):
    """Per ray: (angle, edge distance from c (NaN = none), edge strength). outer > 0: the
    outermost local peak of at least ``outer`` times the ray's strongest, not the strongest
    (a ball's dim rim on its dark side, outside the stronger edge of its lit cap)."""
    ang = np.arange(n_rays) * (2 * np.pi / n_rays)
    step = max(0.2, r / 20.0)
    s = np.arange(0.45 * r, 1.65 * r + step, step)
    dx, dy = np.cos(ang), np.sin(ang)
    mx = (c[0] + dx[:, None] * s[None]).astype(np.float32)
    my = (c[1] + dy[:, None] * s[None]).astype(np.float32)
    prof = cv2.remap(sm, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=(-1, -1, -1))
    inside = (mx >= 0) & (mx <= sm.shape[1] - 1) & (my >= 0) & (my <= sm.shape[0] - 1)
    der = np.linalg.norm(np.diff(prof, axis=1), axis=-1) / step          # (n, len(s) - 1)
    der[~(inside[:, 1:] & inside[:, :-1])] = 0.0
    mid = 0.5 * (s[1:] + s[:-1])
    prior = np.exp(-0.5 * ((mid - r) / (radius_sd * r)) ** 2)
    score = der * prior[None]
    k = np.argmax(score, axis=1)               # the prior chooses which edge ...
    if outer > 0 and score.shape[1] >= 3:
        peak = np.zeros_like(score, bool)
        peak[:, 1:-1] = (score[:, 1:-1] >= score[:, :-2]) & (score[:, 1:-1] >= score[:, 2:])
        peak &= score >= outer * score.max(axis=1, keepdims=True)
        last = score.shape[1] - 1 - np.argmax(peak[:, ::-1], axis=1)
        k = np.where(peak.any(axis=1), last, k)
    rows = np.arange(n_rays)
    # ... and the edge is the peak of the change itself, climbed to from there: where a
    # blurred edge is wider than the prior (small balls), der * prior peaks anywhere on its
    # flank and every start radius looked right (tuning scene 5: 6 px balls, blur 1.3 px)
    for _ in range(int(np.ceil(CLIMB_PX / step))):
        up = (k < len(mid) - 1) & (der[rows, np.minimum(k + 1, len(mid) - 1)] > der[rows, k])
        down = ~up & (k > 0) & (der[rows, np.maximum(k - 1, 0)] > der[rows, k])
        if not (up.any() or down.any()):
            break
        k = k + up - down
    kk = np.clip(k, 1, len(mid) - 2)
    # ... but the edge's sub-pixel place is the change itself: locating the peak of der * prior
    # pulled every edge towards the expected radius about the current centre (by about half the
    # offset when the edge is as wide as the prior), so the fit stopped short of the outline's
    # centre, on the side the start came from (the lit side: 0.2-0.35 px too high, tuning scenes)
    a, b, cc = der[rows, kk - 1], der[rows, kk], der[rows, kk + 1]
    den = a - 2 * b + cc
    off = np.where(np.abs(den) > 1e-9, 0.5 * (a - cc) / np.where(den == 0, 1, den), 0.0)
    dist = mid[kk] + np.clip(off, -1, 1) * step
    strength = der[rows, k]
    dist[(k == 0) | (k == len(mid) - 1)] = np.nan
    return ang, dist, strength


def ray_smoothing(r: float) -> float:
    """Gaussian sigma (px) of the image the rays read. Smoothing moves an outline whose inside is
    shaded (brighter towards the lit rim): the wider the blur, the farther the edge's peak moves
    off the rim (r / 10 put the lit side 0.3 px out on 15 px balls, tuning scenes 7-9)."""
    return float(np.clip(r / 25.0, 0.5, SMOOTH_MAX_PX))


def _residuals(p: np.ndarray, ok: np.ndarray, c, rr) -> np.ndarray:
    """(n,) the edges' distance to the circle (c, rr) (inf where a ray has no edge)."""
    return np.where(ok, np.linalg.norm(p - c, axis=1) - rr, np.inf)


def _mad_sd(res: np.ndarray, ok: np.ndarray) -> float:
    """Robust SD of the edges' residuals (0.25 px at least)."""
    return max(0.25, 1.4826 * float(np.median(np.abs(res[ok]))))


def _tukey(res: np.ndarray, ok: np.ndarray, cut: float) -> np.ndarray:
    """(n,) Tukey biweights of the residuals for the cut-off ``cut`` (0 where a ray has no edge)."""
    u = res / cut
    return np.where(np.abs(u) < 1, (1 - u * u) ** 2, 0.0) * ok


def fit_outline(s: Search, c, rr: float, cut: float | None = None) -> Fit | None:
    """The outline circle from the start (c, rr): rays from the centre, a Tukey-weighted circle fit
    to their edges (3 reweightings), rays again from its centre until it moves < 0.01 px
    (FIT_ROUNDS at most). None when it leaves 0.5-1.6 r or ``reach`` of g, or too few edges.

    cut=None, a free fit: the cut-off is 4.685 robust SDs of the residuals, the first ones about
    the rays' median edge distance (the start's radius is only the expected one); rays are re-cast
    at the mean of the fitted and the expected radius; at least 2 rounds; < 3 total weight fails.
    cut (px), a held fit: the cut-off is fixed, the residuals about the current circle, rays cast
    at the fitted radius; fewer than 6 weighted edges fail."""
    fit = None
    for it in range(FIT_ROUNDS):
        ang, dist, strength = ray_edges(s.sm, c, rr if (cut is not None or it == 0) else 0.5 * (rr + s.r),
                                        s.n_rays, s.radius_sd, s.outer)
        ok = np.isfinite(dist)
        if ok.sum() < 6:
            return None
        p = c + np.c_[np.cos(ang), np.sin(ang)] * np.where(ok, dist, 0.0)[:, None]
        res = np.where(ok, dist - np.nanmedian(dist), np.inf) if cut is None else _residuals(p, ok, c, rr)
        cn, rn = c, rr
        for _ in range(3):                                  # Tukey IRLS
            if cut is None:
                w = _tukey(res, ok, 4.685 * _mad_sd(res, ok))
                if w.sum() < 3:
                    return None
            else:
                w = _tukey(res, ok, cut)
                if (w > 0).sum() < 6:
                    return None
            cn, rn = fit_circle(p[ok], w[ok], cn, rn)
            res = _residuals(p, ok, cn, rn)
        # a ray is on the outline within max(0.5 px, 2.5 robust SDs, 8% of the radius)
        inl = ok & (np.abs(res) < max(0.5, 2.5 * _mad_sd(res, ok), 0.08 * rn))
        if not (0.5 * s.r < rn < 1.6 * s.r) or np.linalg.norm(cn - s.g) > s.reach:
            return None
        moved = float(np.linalg.norm(cn - c))
        c, rr = cn, rn
        fit = Fit(c, float(rr), ang, p, ok, res, inl, strength)
        if moved < 0.01 and (it >= 1 or cut is not None):
            break
    return fit


def tol(r: float) -> float:
    """The consensus tolerance (px) of a ball of expected radius r."""
    return max(0.5, CONSENSUS_TOL * r)


def on_circle(fit: Fit, r: float) -> np.ndarray:
    """(n,) bool: the fit's rays whose edge lies on its circle within the consensus tolerance."""
    return fit.ok & (np.abs(fit.res) < tol(r))


def consensus(fit: Fit, s: Search):
    """(centre, radius) of the circle of about the expected radius (within RADIUS_BAND) that more of
    the fit's ray edges lie on (within the consensus tolerance) than its own circle, else None."""
    return consensus_circle(fit.p, fit.ok, s.r, RADIUS_BAND, s.g, s.reach, tol(s.r), int(on_circle(fit, s.r).sum()))
