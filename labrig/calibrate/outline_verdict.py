"""Whether a circle fitted to a ball's ray edges is a ball: "ok", "occluded" or "none".

Why this module exists: the ball finder (labrig.calibrate.ball_finder) casts rays about a
predicted ball and fits a circle to one edge per ray; what the fit's rays say about it is a
judgement of its own, kept apart from the fitting:

* "none" when too few rays lie on the circle or their edges are too weak for the window's
  own edge noise (no outline of about the expected size there);
* "ok" when enough rays agree all round;
* "occluded" when the agreeing rays leave a large gap (something in front of part of the
  ball) or too few agree. A gap whose rays have their edge farther out than the circle (a rim
  merged with what is behind it), not inside it, is no sign of occlusion.
"""
from __future__ import annotations

import dataclasses

import numpy as np

MIN_INLIERS = 0.72          # share of rays on the outline for an "ok" ball
MAX_GAP_DEG = 75.0
MERGED_MIN = 0.6            # ... or this share of rays on it, gaps of at most MERGED_GAP_DEG, and no gap over
MERGED_GAP_DEG = 120.0      # MAX_GAP_DEG of rays whose edge is inside the circle (something in front of the ball)
ROUND_TOL = 0.12            # roundness: a ray is on the circle within max(0.5 px, 12%)
NONE_BELOW = 0.35           # "none" below this share of rays on the outline ...
WEAK_EDGE = 3.0             # ... or with its median edge below max(3 grey levels per px, 2x the window's median)


@dataclasses.dataclass
class Verdict:
    status: str               # "ok" | "occluded" | "none"
    inliers: float            # share of rays on the outline
    gap_deg: float            # largest angular gap between outline rays
    strength: float           # median edge strength on the outline (grey levels per px)
    roundness: float          # share of rays whose edge is within max(0.5 px, ROUND_TOL) of the circle


def largest_gap(a: np.ndarray) -> float:
    """The largest angular gap (degrees) between the given ray angles (360 when none)."""
    if not len(a):
        return 360.0
    a = np.sort(a)
    return float(np.degrees(np.max(np.diff(np.r_[a, a[0] + 2 * np.pi]))))


def judge(ang: np.ndarray, ok: np.ndarray, res: np.ndarray, inl: np.ndarray, strength: np.ndarray,
          rr: float, noise: float) -> Verdict:
    """The verdict on a fitted circle of radius rr from its rays: angles (n,), which have an edge
    (n,), their edges' distance to the circle (n,), which lie on the outline (n,), their edge
    strengths (n,); noise: the window's median edge magnitude."""
    frac = float(inl.mean())
    tight = float((ok & (np.abs(res) < max(0.5, ROUND_TOL * rr))).mean())
    gap = largest_gap(ang[inl])
    strength_med = float(np.median(strength[inl])) if inl.any() else 0.0
    if frac < NONE_BELOW or strength_med < max(WEAK_EDGE, 2.0 * noise):
        return Verdict("none", frac, gap, strength_med, tight)
    status = "ok" if frac >= MIN_INLIERS and gap <= MAX_GAP_DEG else "occluded"
    if status == "occluded" and frac >= MERGED_MIN and gap <= MERGED_GAP_DEG:
        # the rays off the outline may be a rim merged with a background of its own colour (their edge
        # farther out than the circle, or none), not something in front of the ball (an edge inside it)
        scale = max(0.25, 1.4826 * float(np.median(np.abs(res[ok]))))
        beyond = ok & (res > max(0.5, 2.5 * scale, 0.08 * rr))
        if largest_gap(ang[inl | beyond]) <= MAX_GAP_DEG:
            status = "ok"
    return Verdict(status, frac, gap, strength_med, tight)
