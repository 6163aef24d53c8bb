"""A paw in stance is not pulled off the belt's line by its mate's blob (issue 12, the minor errors).

In a side camera the hind paw swinging forward touches the front paw in stance; the two outlines are one
region of paw pixels and its tip lies under their common centroid. The front paw's point went 17-24 px behind
its tip for 5 frames (tuning brown-green-trot seed 1, camera 1, frames 34-38: a minor error at every such
stride). labrig.track.stance says when a point slipped off a stance paw's line; the resolver holds the paw
there (labrig.track.resolve.SideResolver._stance_hold, params.stance_hold_frames).
"""
from __future__ import annotations

import numpy as np
import pytest

from labrig.track.params import TrackParams
from labrig.track.stance import slips, stance_line

from .hidden import replay_start

P = TrackParams()


def _slips(d):
    return slips(np.array(d, float), P.stance_slip_mm, P.stance_lift_mm, P.stance_rise_mm)


def test_a_stance_is_flat_and_goes_back_with_the_belt():
    hist = np.array([[30.0 - 1.6 * k, -21.0, 0.0] for k in range(4)])
    assert np.allclose(stance_line(hist), [30.0 - 1.6 * 4, -21.0, 0.0])
    swing = hist.copy(); swing[:, 0] = 30.0 + 2.0 * np.arange(4)                  # going forward
    rising = hist.copy(); rising[:, 2] = [0.0, 0.5, 1.2, 2.0]
    sliding = hist.copy(); sliding[:, 1] = [-21.0, -20.5, -20.0, -19.5]          # across the belt
    unsteady = hist.copy(); unsteady[:, 0] = [30.0, 29.8, 27.6, 27.4]
    gone = hist.copy(); gone[2, 0] = np.nan
    for h in (swing, rising, sliding, unsteady, gone):
        assert stance_line(h) is None


@pytest.mark.parametrize("d, slipped", [
    ((-1.6, 6.8, -1.9), True),      # brown-green-trot s1 frame 34: 7 mm inward, below the belt (the merged tip)
    ((-2.5, 0.0, 0.0), True),       # behind along the belt
    ((0.3, 0.4, -0.2), False),      # on the line
    ((0.2, 0.4, 2.4), False),       # a front paw's lift-off: risen
    ((2.2, 0.3, 0.8), False),       # a hind paw's first swing frame: stopped going back and rising
    ((2.2, 0.3, 0.1), True),        # ahead without rising: not the paw
])
def test_a_point_slips_off_the_line_unless_it_lifts_off(d, slipped):
    assert _slips(d) is slipped


def _track_brown_green_trot_s1(params):
    rig, run = replay_start("brown-green-trot", 1, 41, params, finish=True)
    return run, np.linalg.norm(run.xy[33:40, 1, 0] - rig.truth.uv[33:40, 1, 0], axis=-1)


def test_the_front_paw_in_stance_keeps_its_tip_while_the_hind_paw_touches_it():
    """Tuning brown-green-trot seed 1 (its first 41 frames), camera 1's right front paw, frames 33-39: held on
    its line (0.1-0.2 px off while tracking), then refilled at the run's end by the gap's curve to the lift-off
    (labrig.track.gaps), a right frame throughout; without the hold 17-24 px behind."""
    run, err = _track_brown_green_trot_s1(None)
    assert np.all(err <= 10.0), np.round(err, 1)      # held on the line; the gap refilled at the end of the run
    assert any(e["kind"] == "stance_hold" and e["paws"] == ["front_right"] for e in run.events)
    _, err_off = _track_brown_green_trot_s1({"stance_hold_frames": 0})
    assert np.max(err_off) > 15.0, np.round(err_off, 1)                 # without it: the minor error
