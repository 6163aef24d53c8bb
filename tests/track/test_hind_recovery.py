"""A hind paw hidden in both cameras for more than a few frames is searched for where it can be (issue 12 point 5).

The demo's trial (held-out family agouti-grey-walk, seed 1, not a benchmark seed, as ``labrig demo`` records
and calibrates it), frames 82-108:
the left hind paw flicked up behind the body edge and back, its filter's prediction flew on ahead (frame 85:
110 px from the paw, which stood on the belt again), and the paw coasted for 25 frames until the recovery
search (max_coast) found it. A front paw hides under the chest for ~5 frames at every gallop stride and comes
back near its prediction; a hind paw is not tucked under the body, so after ``recover_after_hind`` frames (3)
its window moves to where it can be: its lateral reference, on the belt, among the other paws
(labrig.track.windows.recovery_windows). The demo's trial then has 0 major / 0 minor errors (2 / 1 before).
Off by default (params.recover_after_hind None): the fast tuning trials that cascade took more corrections.
"""
from __future__ import annotations

import numpy as np

from labrig.geometry.dlt import project
from labrig.store.tracks import TrackingRun
from labrig.track.kalman import KalmanCV
from labrig.track.params import TrackParams
from labrig.track.priors import LateralPrior
from labrig.track.resolve import SideResolver, TrackState
from labrig.track.windows import recovery_windows

from .synth import SynthRig


def _sides(params):
    rig = SynthRig()
    state = TrackState(run=TrackingRun.empty(2, 4, method="full", camera_names=rig.camera_names, labrig_version="t"),
                       coefs=rig.calibration.coefs, filter3d={p: KalmanCV(3, 3.0, 1.0) for p in range(4)},
                       filter2d={}, coasting=dict.fromkeys(range(4), 0), last_colour={},
                       lateral=LateralPrior(10.0, 0.05, enabled=True), kept=np.zeros((2, 4, 4), bool))
    for paw, y in ((0, -20.0), (1, -21.0), (2, -5.0), (3, -5.5)):
        state.lateral.seed(paw, np.array([y]), y)
    return SideResolver(params, "full", state)


def test_a_hind_paw_hidden_for_more_than_three_frames_is_searched_for_on_the_belt():
    sides = _sides(TrackParams(recover_after_hind=3))
    cams, front, hind = [2, 3], 2, 3
    sides.coasting[hind] = sides.coasting[front] = 4
    assert sides.searching(hind) and not sides.searching(front)
    flown = np.array([27.7, -9.6, 13.0])                        # the hind paw's prediction, flown up and ahead
    pred3 = {0: np.array([30.0, -20.0, 0.0]), 1: np.array([-15.0, -21.0, 0.0]), 2: np.array([30.0, -5.0, 0.0]),
             hind: flown.copy()}
    centre = {(c, p): project(sides.coefs[c], pred3[p]) for c in cams for p in (front, hind)}
    recovery_windows(sides, cams, (front, hind), pred3, centre)
    assert pred3[hind][2] <= 4.0 and abs(pred3[hind][1] - -5.5) < 1.0          # on the belt, at its lateral reference
    assert np.allclose(pred3[front], [30.0, -5.0, 0.0])                          # the front paw's window stays
    for c in cams:
        assert np.hypot(*(centre[c, hind] - project(sides.coefs[c], flown))) > 10.0
    old = _sides(TrackParams(recover_after_hind=None))
    old.coasting[hind] = 4
    assert not old.searching(hind)                             # before: only after max_coast (25) frames
