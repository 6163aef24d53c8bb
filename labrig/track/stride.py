"""A paw's own last stride as the prediction of a hidden paw (method full, labrig.track.spline_guide).

The shipped stride templates are one animal's walk, warped in time and scaled
to fit a history; a gallop's swing has another shape, and a template fitted
to one and a half strides of one predicted a hidden front paw 30-70 px off
over 5-10 frames (brown-grey-gallop, fitted to the exact 2D truth). A paw on
a treadmill repeats its stride: when a camera's track of the paw before it
hid is periodic (over its last frames, one stride back it was where it is
now, within ``max_rms`` px after the common drift), the paw is predicted
where it was one stride before, shifted by that drift. The period is the
shift in frames (at least ``min_period``) that repeats those frames best.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike


@dataclasses.dataclass(frozen=True)
class StrideRepeat:
    """The last ``period`` frames of a track (oldest first), repeated; same ``predict`` as SplineFit."""
    last: np.ndarray          # (period + 1, 2) the track's last period + 1 points
    period: int
    rms_u: float              # how well one stride repeated in the history (px)

    def predict(self, steps_ahead: ArrayLike) -> np.ndarray:
        """(n, 2) predicted (u, v) ``steps_ahead`` frames after the last point (steps >= 1)."""
        s = np.maximum(np.atleast_1d(np.asarray(steps_ahead, int)), 1)
        p = self.period
        drift = self.last[-1] - self.last[0]
        cycles = (s - 1) // p + 1
        return self.last[1 + (s - 1) % p] + cycles[:, None] * drift


def stride_repeat(uv: np.ndarray, min_period: int, max_rms: float, window: int = 15,
                  horizon: int = 0) -> StrideRepeat | None:
    """The history ``uv`` (N, 2, finite, oldest first) as a repeating stride, or None when it does not repeat.

    A period P is judged on the last ``window`` frames against the same frames P before (after their mean
    shift): a trial's speed changes, and with it the stride, so only the latest stride says what comes next.
    Of the periods that repeat it within 1 px of the best, the shortest (two strides repeat as well as one).
    ``horizon``: the ``horizon`` frames that will be predicted (those that followed the last window one stride
    back) must also have repeated the stride before them within ``max_rms``: a paw hides at the same phase
    of every stride, and a wrong track there once would otherwise be copied into every stride after it.
    """
    uv = np.asarray(uv, float)
    n = len(uv)
    cost = {p: _rms(uv[n - window:] - uv[n - window - p:n - p]) for p in range(min_period, n - window + 1)}
    if not cost or min(cost.values()) > max_rms:
        return None
    best = min(cost.values())
    p = next(p for p in sorted(cost) if cost[p] <= best + 1.0
             and cost[p] <= cost.get(p - 1, np.inf) and cost[p] <= cost.get(p + 1, np.inf))
    if horizon:
        a, h = n - p, min(horizon, p)                # a: the frame one stride before the first predicted one
        if a - p < 0 or _rms(uv[a:a + h] - uv[a - p:a - p + h]) > max_rms:
            return None
    return StrideRepeat(uv[-p - 1:].copy(), p, cost[p])


def _rms(d: np.ndarray) -> float:
    """RMS length of the (k, 2) differences after their mean (a drift) is taken off."""
    return float(np.sqrt(np.mean(np.sum((d - d.mean(axis=0)) ** 2, axis=1))))
