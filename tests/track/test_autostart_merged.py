"""The automatic start is never sure of a paw whose blob is two paws run together (issue 12, part 6).

Tuning family black-green-walk, seed 1, frame 0: in cam3 the front left paw touches the far side's paw
seen under the body, and the two make one paw-coloured blob. Its tip (the centroid column's bottom) lies
between the paws, 14 px off the front left paw's tip, but along the side's epipolar line, so the pair
reprojected within 3.3 px and the start was sure of it.
"""
from __future__ import annotations

import numpy as np

from labrig.conventions import PAWS
from labrig.sim.rig import SimRig
from labrig.track.autostart import find_paws
from labrig.track.source import as_source


def _found():
    rig = SimRig(seed=1, n_frames=2, family="black-green-walk")
    return rig, find_paws(as_source(rig))


def test_a_merged_blob_is_cut_to_its_paw_and_no_sure_paw_is_off():
    rig, found = _found()
    errs = {(c, PAWS[p]): float(np.hypot(*(xy - rig.truth.uv[0, c, p]))) for (c, p), xy in found.points.items()}
    # every paw it is sure of is on its tip in both cameras (without the size check: front_left 13.9 px off)
    assert errs and max(errs.values()) < 3.0, errs
    # ... and the merged blob's end that is the paw is found (with the size check alone: front_left asked)
    assert "front_left" not in found.unsure, found.why
    assert errs[2, "front_left"] < 3.0 and errs[3, "front_left"] < 3.0
