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

At the end of a run (:func:`redraw_emerging`) a filled gap is redrawn to the
third detection after it: a paw that was hidden behind the body (a front paw
at swing onset, ~5 frames at a gallop) comes out under the body edge and is
first seen only partly, its front, so the first two detections after the gap
lie ahead of the tip along travel (tuning gallops, mean over front paws: +2.1
to +6.6 px, +1.2 to +4.5 px; the third +0.5 to +1.9, the fourth ~0), and the
curve that ended at the first one carried that lead into the gap (+2 to +7 px).
A detection that lies behind the new curve was not partly seen: then the gap
is left as it is.
"""
from __future__ import annotations

import numpy as np

from labrig.store.tracks import STATUS

SEEN = (STATUS["detected"], STATUS["corrected"])
TRACKED = SEEN + (STATUS["interpolated"],)


def fill_gap(xy: np.ndarray, status: np.ndarray, n: int, c: int, p: int, max_gap: int, gap_kinds: tuple[int, ...],
             last: bool = False, kept: np.ndarray | None = None) -> list[int]:
    """Fill the gaps of camera c, paw p that frame n's arrival completes (in place); the frames filled.

    Frame n is the one just tracked: the gap a detection at n - 1 ends is filled
    (with frame n's detection for the end velocity), and with ``last`` (the final
    frame) also the gap a detection at n ends. xy (F, C, P, 2) and status (F, C, P)
    of a run; gap_kinds: the status codes a gap may consist of (predicted, and
    remapped if it is to be replaced too). kept (F, C, P) bool or None: frames whose point is an estimate
    to keep (a hind paw's point remapped from a one-camera view, labrig.track.resolve): never filled, and a curve
    may start or end at them as at a detection.
    """
    out = []
    keep = kept[:, c, p] if kept is not None else np.zeros(len(status), bool)
    if n >= 1:
        after = xy[n, c, p].astype(float) if status[n, c, p] in SEEN or keep[n] else None
        out += _fill(xy, status, n - 1, c, p, max_gap, gap_kinds, after, keep)
    if last:
        out += _fill(xy, status, n, c, p, max_gap, gap_kinds, None, keep)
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
          after: np.ndarray | None, keep: np.ndarray) -> list[int]:
    """Fill the gap that the detection (or kept point) at frame e ends; ``after``: the seen point at e + 1 or
    None; ``keep`` (F,) bool: the frames kept as they are, a curve's possible ends."""
    if not (status[e, c, p] in SEEN or keep[e]):
        return []
    k = 0
    while k < e and status[e - 1 - k, c, p] in gap_kinds and not keep[e - 1 - k]:
        k += 1
        if k > max_gap:
            return []
    a = e - k - 1
    if k == 0 or a < 0 or not (status[a, c, p] in SEEN or keep[a]):
        return []
    p0, p1 = xy[a, c, p].astype(float), xy[e, c, p].astype(float)
    T = k + 1                                     # frames from one detection to the next
    chord = (p1 - p0) / T
    v1 = after - p1 if after is not None else chord
    v0 = _velocity_before(xy, status, a, c, p, chord)
    xy[a + 1:e, c, p] = _hermite(p0, v0, p1, v1, T)
    status[a + 1:e, c, p] = STATUS["interpolated"]
    return list(range(a + 1, e))


EMERGE_SKIP = 2           # detections after a filled gap redrawn at the end of a run (the paw partly seen)
EMERGE_STEPS = 3          # ... the curve's end velocities: from this many seen steps at each end (_end_velocities)
EMERGE_BEHIND_PX = 2.0    # ... and kept only if no such detection lies more than this behind it along its chord
EMERGE_ACROSS_PX = 3.0    # ... nor farther off it across the chord than this and than it lies ahead


def redraw_emerging(xy: np.ndarray, status: np.ndarray, c: int, p: int, start: int, skip: int = EMERGE_SKIP,
                    steps: int = EMERGE_STEPS, max_across: float | None = EMERGE_ACROSS_PX) -> list[int]:
    """At the end of a run: each filled gap of camera c, paw p from frame ``start`` on, with the first ``skip``
    detections after it, redrawn (in place) as the cubic Hermite curve from the last seen frame before the gap
    to the next detection (module docstring); the frames redrawn.

    The end velocities come from ``steps`` frame-to-frame steps of seen frames before and after the curve
    (:func:`_end_velocities`), and a gap is left as it is unless both ends have them. Only detections are redrawn: a
    corrected frame (the user's click) ends the skipping and is the curve's end as it is. A partly seen
    paw shows its front, so its detection leads the curve along the curve's chord (the swing's direction);
    one more than ``EMERGE_BEHIND_PX`` behind it says the curve is wrong there (tuning black-green-walk
    seed 1: a hind paw's tip doubling back 30 px within 4 frames, seen right), and the gap is left as it is.
    So it is when a detection lies off the curve across the chord by more than ``max_across`` px and more than
    it lies ahead (None: not checked): the part of a paw that shows is its front, ahead along travel, and a
    detection off to the side was seen whole, where the paw is (tuning white-grey-fast seed 1, left front paw,
    camera 2, frames 144-149: two detections 6.7 px across the chord and ~0 ahead; redrawn, 2 frames went over
    15 px, a minor error; 9 tuning families x seeds 1-2: minor errors 49 -> 48, none more on any trial).
    """
    out: list[int] = []
    s = status[:, c, p]
    F = len(s)
    f = max(start, 1)
    while f < F:
        if s[f] != STATUS["interpolated"] or s[f - 1] not in SEEN:
            f += 1
            continue
        g = f
        while g < F and s[g] == STATUS["interpolated"]:
            g += 1
        k = 0
        while k < skip and g + k < F and s[g + k] == STATUS["detected"]:
            k += 1
        a, e = f - 1, g + k                            # the curve's ends: the last seen frame, the next trusted one
        if k and a - steps >= 0 and e + steps < F and all(s[i] in SEEN for i in range(a - steps, a + 1)) \
                and all(s[i] in SEEN for i in range(e, e + steps + 1)):
            p0, p1 = xy[a, c, p].astype(float), xy[e, c, p].astype(float)
            v0, v1 = _end_velocities(xy[:, c, p], a, e, steps)
            curve = _hermite(p0, v0, p1, v1, e - a)
            chord = (p1 - p0) / max(float(np.hypot(*(p1 - p0))), 1e-9)
            off = xy[g:e, c, p].astype(float) - curve[g - a - 1:]
            lead, across = off @ chord, np.abs(off @ np.array([-chord[1], chord[0]]))
            sideways = max_across is not None and bool(np.any(across > np.maximum(max_across, lead)))
            if lead.min() >= -EMERGE_BEHIND_PX and not sideways:
                xy[a + 1:e, c, p] = curve
                status[a + 1:e, c, p] = STATUS["interpolated"]
                out += list(range(a + 1, e))
        f = e if k else g
    return out


def _end_velocities(xy: np.ndarray, a: int, e: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """The curve's velocities (px/frame) at frames a and e from the seen points a - steps..a and e..e + steps
    (xy (F, 2)). Along the image rows (u): the median step of each side. Down the image (v): the slope at
    a and e of one cubic fitted by least squares to both sides' points, the paw's instant vertical velocity
    at the gap's ends. The median step is the velocity ~steps/2 frames away from its end; in a swing's rise
    and fall that is ~40% steeper than at the end, and the redrawn curve rose too high mid-gap (tuning
    agouti-green-gallop s3 x 300 frames, the interpolated frames' mean dy: -3.4 px; with the cubic's slopes
    -1.0). Along u the instant velocities are worse (the same gaps redrawn from the stored points: +2.3 px
    ahead of the tip along travel, +2.2 with the true ones, +1.1 with the median steps): the Hermite does
    not have a swing's forward profile."""
    t = np.r_[np.arange(a - steps, a + 1), np.arange(e, e + steps + 1)]
    mid = 0.5 * (a + e)
    c3, c2, c1, _ = np.polyfit(t - mid, xy[t, 1].astype(float), 3)           # v(t), highest power first
    x0, x1 = a - mid, e - mid
    u0 = float(np.median(np.diff(xy[a - steps:a + 1, 0].astype(float))))
    u1 = float(np.median(np.diff(xy[e:e + steps + 1, 0].astype(float))))
    return (np.array([u0, 3.0 * c3 * x0 * x0 + 2.0 * c2 * x0 + c1]),
            np.array([u1, 3.0 * c3 * x1 * x1 + 2.0 * c2 * x1 + c1]))


def _hermite(p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, v1: np.ndarray, T: int) -> np.ndarray:
    """(T - 1, 2) points of the cubic Hermite curve from p0 (velocity v0 px/frame) to p1 (v1) over T frames."""
    t = (np.arange(1, T) / T)[:, None]
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    return h00 * p0 + h10 * T * v0 + h01 * p1 + h11 * T * v1
