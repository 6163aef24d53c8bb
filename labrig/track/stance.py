"""A paw in stance moves with the belt: its line, and a point that slips off it (method full).

On a treadmill a paw in stance rests on the belt and is carried backwards
with it (world -X at the belt's speed): its lateral position and height stay
put. So when a paw has been seen on such a line for a few frames and the
next point leaves the line along the belt or across it without rising (a
lift-off rises, or stops going back and starts to rise), the point is not
that paw: it is another blob run into it. In a side camera that is the mate's
swing paw touching the stance paw (a type II collision): the two outlines are
one region, and its tip lies under their common centroid, 17-24 px behind the
stance paw's tip (tuning brown-green-trot s1, camera 1, frames 34-38; its 3D
7 mm inward and 2 mm below the belt). labrig.track.resolve holds the paw on
its line while that lasts.
"""
from __future__ import annotations

import numpy as np

FLAT_MM = 1.0        # a stance: lateral position and height within this over the frames judged
STEADY_MM = 0.6      # ... and its steps back along X within this of each other


def stance_line(hist: np.ndarray) -> np.ndarray | None:
    """The point the belt carries a paw to next, from its last 3D points ``hist`` (k, 3), oldest first;
    None when they are not a stance (not flat, not going back along X at a steady pace, not finite)."""
    hist = np.asarray(hist, float)
    if len(hist) < 3 or not np.all(np.isfinite(hist)):
        return None
    steps = np.diff(hist[:, 0])
    if np.ptp(hist[:, 1]) > FLAT_MM or np.ptp(hist[:, 2]) > FLAT_MM or not np.all(steps < 0) \
            or np.ptp(steps) > STEADY_MM:
        return None
    return np.array([hist[-1, 0] + steps.mean(), hist[:, 1].mean(), hist[:, 2].mean()])


def slips(d: np.ndarray, slip_mm: float, lift_mm: float, rise_mm: float) -> bool:
    """True when a point ``d`` (mm, the point minus the stance line's) left the line without lifting off.

    Off the line: more than ``slip_mm`` along or across the belt, or below it. A lift-off: risen more than
    ``lift_mm``, or more than ``rise_mm`` while ahead of the line (a hind paw's first swing frame rises
    only 0.7-0.9 mm, and it has stopped going back: tuning white-grey-fast s1, frames 17, 34, 51)."""
    d = np.asarray(d, float)
    if d[2] > lift_mm or (d[0] > 0 and d[2] > rise_mm):
        return False
    return bool(abs(d[0]) > slip_mm or abs(d[1]) > slip_mm or d[2] < -slip_mm)
