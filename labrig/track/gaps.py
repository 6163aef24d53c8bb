"""Gap filling: a paw seen again after a short gap is interpolated back over the gap.

Tracking is offline, so once a camera detects a paw at frame n after at most
``max_gap`` frames of prediction (or remapping from the pair camera) that
follow a detection, those frames are replaced by the cubic Hermite curve
between the two detections (status interpolated). Its start velocity is the
tracked velocity before the gap; the velocity after it is not known yet, so
the chord's is used. A prediction made before the paw was seen again is not
better than a curve that also knows where it reappeared.
"""
from __future__ import annotations

import numpy as np

from labrig.tracks import STATUS

SEEN = (STATUS["detected"], STATUS["corrected"])


def fill_gap(xy: np.ndarray, status: np.ndarray, n: int, c: int, p: int, max_gap: int, gap_kinds) -> range:
    """Fill the gap of camera c, paw p that a detection at frame n ends (in place); the frames filled.

    xy (F, C, P, 2) and status (F, C, P) of a run; gap_kinds: the status codes a
    gap may consist of (predicted, and remapped if it is to be replaced too).
    """
    if status[n, c, p] not in SEEN:
        return range(0)
    k = 0
    while k < n and status[n - 1 - k, c, p] in gap_kinds:
        k += 1
        if k > max_gap:
            return range(0)
    a = n - k - 1
    if k == 0 or a < 0 or status[a, c, p] not in SEEN:
        return range(0)
    p0, p1 = xy[a, c, p].astype(float), xy[n, c, p].astype(float)
    T = k + 1                                     # frames from one detection to the next
    v1 = (p1 - p0) / T
    v0 = p0 - xy[a - 1, c, p] if a >= 1 and status[a - 1, c, p] in SEEN else v1
    t = (np.arange(1, T) / T)[:, None]
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    xy[a + 1:n, c, p] = h00 * p0 + h10 * T * v0 + h01 * p1 + h11 * T * v1
    status[a + 1:n, c, p] = STATUS["interpolated"]
    return range(a + 1, n)
