"""Gap filling: a paw seen again after a short gap is interpolated back over the gap.

Tracking is offline, so once a camera detects a paw again after at most
``max_gap`` frames of prediction (or remapping from the pair camera) that
follow a detection, those frames are replaced by the cubic Hermite curve
between the two detections (status interpolated). Its start velocity is the
tracked velocity before the gap, its end velocity the tracked velocity after
it: the fill waits one frame for it (a swing paw reappears decelerating to
land; the chord's mean velocity there bends the curve the wrong way). At the
last frame of a trial, or when the frame after is not seen, the chord's
velocity is used. A prediction made before the paw was seen again is not
better than a curve that also knows where it reappeared.
"""
from __future__ import annotations

import numpy as np

from labrig.store.tracks import STATUS

SEEN = (STATUS["detected"], STATUS["corrected"])
TRACKED = SEEN + (STATUS["interpolated"],)


def fill_gap(xy: np.ndarray, status: np.ndarray, n: int, c: int, p: int, max_gap: int, gap_kinds: tuple[int, ...],
             last: bool = False) -> list[int]:
    """Fill the gaps of camera c, paw p that frame n's arrival completes (in place); the frames filled.

    Frame n is the one just tracked: the gap a detection at n - 1 ends is filled
    (with frame n's detection for the end velocity), and with ``last`` (the final
    frame) also the gap a detection at n ends. xy (F, C, P, 2) and status (F, C, P)
    of a run; gap_kinds: the status codes a gap may consist of (predicted, and
    remapped if it is to be replaced too).
    """
    out = []
    if n >= 1:
        after = xy[n, c, p].astype(float) if status[n, c, p] in SEEN else None
        out += _fill(xy, status, n - 1, c, p, max_gap, gap_kinds, after)
    if last:
        out += _fill(xy, status, n, c, p, max_gap, gap_kinds, None)
    return out


def _velocity_before(xy: np.ndarray, status: np.ndarray, a: int, c: int, p: int, default: np.ndarray,
                     n_diff: int = 3) -> np.ndarray:
    """Median of up to n_diff frame-to-frame steps of the seen track ending at frame a.

    One step of a detected track carries its jitter (a few px) into the curve's
    tangent, multiplied by the gap's length; the median of three does not. Steps
    from an interpolated frame count (a paw at swing onset often reappears for a
    frame between two gaps; the chord's mean speed would start the curve too fast).
    """
    steps = []
    for k in range(a, max(0, a - n_diff), -1):
        if status[k - 1, c, p] not in TRACKED:     # an earlier gap's curve is the best estimate there
            break
        steps.append(xy[k, c, p].astype(float) - xy[k - 1, c, p])
    return np.median(steps, axis=0) if steps else default


def _fill(xy: np.ndarray, status: np.ndarray, e: int, c: int, p: int, max_gap: int, gap_kinds: tuple[int, ...],
          after: np.ndarray | None) -> list[int]:
    """Fill the gap that the detection at frame e ends; ``after``: the seen point at e + 1 or None."""
    if status[e, c, p] not in SEEN:
        return []
    k = 0
    while k < e and status[e - 1 - k, c, p] in gap_kinds:
        k += 1
        if k > max_gap:
            return []
    a = e - k - 1
    if k == 0 or a < 0 or status[a, c, p] not in SEEN:
        return []
    p0, p1 = xy[a, c, p].astype(float), xy[e, c, p].astype(float)
    T = k + 1                                     # frames from one detection to the next
    chord = (p1 - p0) / T
    v1 = after - p1 if after is not None else chord
    v0 = _velocity_before(xy, status, a, c, p, chord)
    t = (np.arange(1, T) / T)[:, None]
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    xy[a + 1:e, c, p] = h00 * p0 + h10 * T * v0 + h01 * p1 + h11 * T * v1
    status[a + 1:e, c, p] = STATUS["interpolated"]
    return list(range(a + 1, e))
