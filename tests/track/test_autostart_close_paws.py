"""The automatic start names a side's front and hind paws by sole size when they are close (issue 12, part 7).

Tuning family brown-green-trot, seed 1, frame 0: the right hind paw lands 11.8 mm behind the right front
one (a trot). The start took front and hind at least 15 mm apart, so it found no pair of paws on the right
side and asked for both. Paws closer than HIND_LARGER_BELOW_MM are now named by size: the hind paw's
blobs are about twice the front's (628/620 px against 315/285 px in cam1/cam2).
"""
from __future__ import annotations

import numpy as np

from labrig.conventions import PAWS
from labrig.sim.rig import SimRig
from labrig.track.autostart import find_paws
from labrig.track.source import as_source


def test_close_front_and_hind_paws_are_named_by_size_and_sure():
    rig = SimRig(seed=1, n_frames=2, family="brown-green-trot")
    found = find_paws(as_source(rig))
    # the right side's paws, 11.8 mm apart along the belt, are found (before: "no pair of paws on the side")
    assert not found.unsure, found.why
    errs = {(c, PAWS[p]): float(np.hypot(*(xy - rig.truth.uv[0, c, p]))) for (c, p), xy in found.points.items()}
    # ... and each on its own paw's tip (front not swapped with hind) in both cameras
    assert len(errs) == 8 and max(errs.values()) < 3.0, errs


def test_close_paws_are_named_only_when_the_hind_is_larger_in_both_cameras():
    from labrig.track.autostart import HIND_LARGER_BELOW_MM, hind_told_apart
    assert hind_told_apart(HIND_LARGER_BELOW_MM + 1.0, (500, 500), (300, 300))    # far apart: by order alone
    assert hind_told_apart(11.8, (315, 285), (628, 620))                         # the traced scene
    assert not hind_told_apart(5.0, (628, 620), (315, 285))   # the foremost is the larger: a hind paw ahead
    assert not hind_told_apart(5.0, (315, 285), (628, 300))   # larger in one camera only: not told apart
