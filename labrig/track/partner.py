"""The paw that swings with a hidden paw, as its prediction (method full, labrig.track.spline_guide).

Why this module exists: a paw hidden in both cameras early in a trial has no
stride history yet (labrig.track.stride needs two strides, the template
0.8 of one), and a coasting filter carries the lift-off's small velocity on,
damped, while the paw swings forward 30-50 mm in 10-15 frames. Traced on the
tuning family white-grey-fast (seed 1): the front right paw hides at frame 2,
just after lifting off, and is seen again from frame 7 about 100 px ahead of
its window; its track was then lost at every stride, so no stride history
ever formed. At a trot the diagonal paw lifts off and swings with it (a
bound's or gallop's paired paws within a few frames), and it is seen in the
other side's cameras. When, at the hidden paw's last seen frame, it was in
swing (moving forward relative to the stance paws, which move with the
belt) and another paw tracked now was swinging too, nearest to its velocity,
that partner's motion since then is the hidden paw's: along the belt and in
height; the lateral position stays at the paw's lateral reference.
"""
from __future__ import annotations

import numpy as np

SWING_MM = 1.0          # mm per frame faster along the belt than the stance paws: in swing
Z_NOISE = 0.3           # mm per frame: one rising and the other falling faster than this do not swing together

def swing_partner(xyz: np.ndarray, paw: int, last: int, candidates: list[int], match_mm: float) -> int | None:
    """The paw of ``candidates`` that swings with ``paw`` at frame ``last``, or None.

    ``xyz``: (F, 4, 3) the run's 3D positions (mm; X along the belt, forward positive; Z up). A paw swings
    at ``last`` when its X velocity (``last - 1`` to ``last``) is at least ``SWING_MM`` per frame above
    the stance speed (the slowest X velocity of the four paws: a stance paw moves back with the belt) and it
    is not on the belt surface moving down (Z velocity >= 0 or Z >= 1 mm). Of the candidates that swing,
    the one nearest ``paw``'s (X, Z) velocity, when within ``match_mm`` per frame of it and not falling
    while it rises or the reverse (a gallop's hind paw swings too when a front paw lifts off, landing while
    the front paw rises: 1.0-2.8 mm per frame apart on brown-grey-gallop seeds 1 and 3; white-grey-fast
    seed 1's diagonal pair: 0.7). Never the paw's mate on its own side (front and hind of a side swing
    together only in a pace).
    """
    if last < 1:
        return None
    vel = {q: xyz[last, q].astype(float) - xyz[last - 1, q].astype(float) for q in range(xyz.shape[1])}
    vel = {q: v for q, v in vel.items() if np.all(np.isfinite(v))}
    if paw not in vel or len(vel) < 3:
        return None
    stance = min(v[0] for v in vel.values())

    def swings(q: int) -> bool:
        v = vel[q]
        return bool(v[0] - stance >= SWING_MM and (v[2] >= 0.0 or xyz[last, q, 2] >= 1.0))

    if not swings(paw):
        return None
    mate = paw ^ 1                                     # PAWS: front_right, hind_right, front_left, hind_left
    apart = {q: float(np.hypot(*(vel[q] - vel[paw])[[0, 2]])) for q in candidates
             if q not in (paw, mate) and q in vel and swings(q) and vel[q][2] * vel[paw][2] >= -Z_NOISE ** 2}
    best = min(apart, key=apart.__getitem__, default=None)
    return best if best is not None and apart[best] <= match_mm else None


def partner_point(xyz: np.ndarray, paw: int, last: int, partner: int, partner_now: np.ndarray,
                  z_range: tuple[float, float]) -> np.ndarray | None:
    """``paw``'s 3D point now: its last seen point moved as ``partner`` moved since then (X and Z; Y kept),
    Z within ``z_range``. ``partner_now``: the partner's 3D point at this frame."""
    a, b = xyz[last, paw].astype(float), xyz[last, partner].astype(float)
    d = np.asarray(partner_now, float) - b
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(d))):
        return None
    out = a + np.array([d[0], 0.0, d[2]])
    out[2] = float(np.clip(out[2], max(z_range[0], 0.0), z_range[1]))
    return out
