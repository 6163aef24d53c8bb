"""Smoothing of a finished run's 2D tracks: a local quadratic over a few frames (Savitzky-Golay).

A detection is the centroid of the paw's superpixel; from frame to frame it
jitters by a pixel or two and, when the blob merges with the other paw or is
half hidden, jumps by ten or more for a frame. Tracking is offline, so the
reported track can use the frames after a detection as well as those before
it: a least-squares quadratic through each 5-frame window (20 ms at 250 Hz)
follows a swing without lag and halves a one-frame jump. Only runs of
detected and interpolated frames are smoothed; corrected frames (the user's
own clicks), remapped, predicted and lost ones are left exactly as they are
and end a run.

A quadratic cannot follow a kink: where a paw lifts off or lands at a gallop
the velocity changes by ~10 px in one frame, and the fit moved the points
there by 1-3 px off a tip that was right (tuning family agouti-green-gallop
seed 1: 2D median 0.59 px smoothed, 0.41 not). So with ``keep=(jitter,
jump)`` a point the fit would move by more than ``jitter`` and less than
``jump`` px keeps its own value: below is a detection's jitter, above a
one-frame jump, both of which the fit mends.
"""
from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

from labrig.store.tracks import STATUS

SMOOTHED = (STATUS["detected"], STATUS["interpolated"])


def smooth_tracks(xy: np.ndarray, status: np.ndarray, window: int, order: int = 2, start: int = 0,
                  keep: tuple[float, float] | None = None) -> np.ndarray:
    """Smooth xy (F, C, P, 2) in place over runs of detected/interpolated frames from ``start`` on.

    Returns a (F, C, P) mask of the frames changed. Runs shorter than ``window``
    are left alone; ``window`` must be odd and greater than ``order``. ``keep``
    (jitter, jump) px: a point the fit moves by more than jitter and less than
    jump is left as it is (a kink, module docstring).
    """
    F, C, P = status.shape
    changed = np.zeros((F, C, P), bool)
    if window < 3:
        return changed
    if window % 2 == 0 or window <= order:
        raise ValueError(f"smoothing window must be odd and > order {order}, got {window}")
    ok = np.isin(status, SMOOTHED)
    ok[:start] = False
    for c in range(C):
        for p in range(P):
            col = ok[:, c, p]
            n = start
            while n < F:
                if not col[n]:
                    n += 1
                    continue
                e = n
                while e < F and col[e]:
                    e += 1
                seg = xy[n:e, c, p].astype(float)
                if e - n >= window and np.all(np.isfinite(seg)):
                    fit = savgol_filter(seg, window, order, axis=0, mode="interp")
                    moved = np.linalg.norm(fit - seg, axis=1)
                    use = np.ones(e - n, bool) if keep is None else (moved <= keep[0]) | (moved >= keep[1])
                    xy[n:e, c, p][use] = fit[use]
                    changed[n:e, c, p] = use
                n = e
    return changed
