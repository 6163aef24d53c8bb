"""Feature normalisation and fusion (the paper's Eqs. 4-6, Algorithm 4).

Eq. 4 normalises each feature over the superpixels of one sub-image with
min-max; here the normalisation is guarded (a feature that is equal for every
superpixel carries no information and contributes 0 instead of dividing by
zero). The score returned is 1 - PF of Eq. 6, in [0, 1], lower is better, so
"the superpixel with minimum score" means the same as in the paper.

Weights are immutable tuples; Algorithm 4's collision adjustment returns a
new tuple and never mutates the defaults (the original code did). Its indices
are 1-based as printed in the paper (W1 += 1, W4 -= 1, W7 = 0 for the front
paw; W3 += 2 for the hind paw).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from labrig.errors import TrackingError

WEIGHTS_F: tuple[float, ...] = (2, 0, 4, 2, 2, 0, 1, 4)
WEIGHTS_H: tuple[float, ...] = (2, 0, 4, 1, 2, 0, 2, 4)


def normalise(F: np.ndarray, scales: Sequence[float] | None = None) -> np.ndarray:
    """Guarded min-max per column of (K, 8): 0 for the best (smallest) value, 1 for the worst.

    ``scales`` (one per column, NaN: min-max): a column with a scale is F / scale clipped to
    [0, 1] instead (the learned appearance's colour spread: a superpixel is judged against the
    paw's colour, not only against the other superpixels of the window).
    """
    F = np.asarray(F, dtype=np.float64)
    if F.ndim != 2:
        raise TrackingError(f"features must be (K, n), got {F.shape}")
    lo = F.min(axis=0)
    span = F.max(axis=0) - lo
    ok = span > 1e-12
    out = np.zeros_like(F)
    out[:, ok] = (F[:, ok] - lo[ok]) / span[ok]
    if scales is not None:
        sc = np.asarray(scales, dtype=np.float64)
        use = np.isfinite(sc) & (sc > 0)
        out[:, use] = np.minimum(F[:, use] / sc[use], 1.0)
    return out


def fuse(F: np.ndarray, weights: Sequence[float], scales: Sequence[float] | None = None) -> np.ndarray:
    """(K,) score = sum_k W_k (1 - N_k) / sum W  (= 1 - PF of Eq. 6); lower is better (scales: normalise)."""
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (F.shape[1],):
        raise TrackingError(f"{w.size} weights for {F.shape[1]} features")
    if w.sum() <= 0 or np.any(w < 0):
        raise TrackingError(f"weights must be non-negative with a positive sum, got {tuple(weights)}")
    return normalise(F, scales) @ w / w.sum()


def best_candidates(score: np.ndarray, n: int = 3) -> np.ndarray:
    """Indices of the n lowest scores, best first."""
    n = min(n, score.shape[0])
    idx = np.argpartition(score, n - 1)[:n] if score.shape[0] > n else np.arange(score.shape[0])
    return idx[np.argsort(score[idx], kind="stable")]


def adjust_weights(weights: Sequence[float], front: bool) -> tuple[float, ...]:
    """Algorithm 4: weights during a type II collision (a new tuple; input untouched)."""
    w = list(weights)
    if len(w) != 8:
        raise TrackingError(f"expected 8 weights, got {len(w)}")
    if front:
        w[0] += 1; w[3] = max(0, w[3] - 1); w[6] = 0
    else:
        w[2] += 2
    return tuple(w)
