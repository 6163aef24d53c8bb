"""A pair nearer the other side's paw's lateral reference than its own is that paw's (``params.lateral_sides``).

Traced on the tuning family agouti-green-gallop (seed 1, frames 179-181): the two front paws are only 10-12 mm
apart laterally (their references -5.5 and -17.9 mm), and in the swing both move to within 2-3 mm of each other.
The left cameras see the right front paw next to the left one; its two blobs reconstruct at the right paw's own
point (residual 0.03 px), 7 mm from the left paw's reference, inside the 10 mm lateral tolerance, and the left
front track took it while the right front paw was hidden. Seed 2, frame 98: the same for the right front paw
(pair at Y -15.1 mm, references -23.5 and -10.9). The scene below is frame 180's geometry (world mm).
"""
import numpy as np
import pytest

from labrig.geometry.dlt import project
from labrig.store.tracks import TrackingRun
from labrig.track import collisions as col
from labrig.track.detect import Candidates
from labrig.track.kalman import KalmanCV
from labrig.track.params import TrackParams
from labrig.track.priors import LateralPrior
from labrig.track.resolve import PawContext, SideResolver, TrackState

from .synth import SynthRig

OWN = np.array([18.6, -10.1, 6.8])        # the left front paw's tip
FAR = np.array([25.9, -12.4, 5.7])        # the right front paw's tip, seen by the same cameras
PRED = np.array([25.1, -14.7, 5.7])       # the left paw's prediction, drifted towards the right paw
REF_OWN, REF_FAR = -5.5, -17.9


@pytest.fixture(scope="module")
def pair():
    rig = SynthRig(n_frames=2)
    L = rig.calibration.coefs[:2]
    ca = np.array([project(L[0], FAR), project(L[0], OWN)])
    cb = np.array([project(L[1], FAR), project(L[1], OWN)])
    return rig, L, ca, cb


def test_nearer_other_side_is_the_midline_between_the_references():
    y = np.array([-5.0, -11.0, -12.0, -20.0])
    assert col.nearer_other_side(y, REF_OWN, REF_FAR).tolist() == [False, False, True, True]


def test_a_pair_at_the_other_front_paws_point_is_not_taken(pair):
    _, L, ca, cb = pair
    s = np.zeros(2)
    lat = (REF_OWN, 10.0)
    took = col.choose_pair(L, ca, cb, s, s, pred_xyz=PRED, lateral=lat)
    assert took.xyz == pytest.approx(FAR, abs=0.2)                 # within the tolerance: taken without the rule
    ch = col.choose_pair(L, ca, cb, s, s, pred_xyz=PRED, lateral=lat, lateral_other=REF_FAR)
    assert ch.xyz == pytest.approx(OWN, abs=0.2)
    assert col.choose_pair(L, ca[:1], cb[:1], s[:1], s[:1], pred_xyz=PRED, lateral=lat,
                           lateral_other=REF_FAR) is None


def _resolver(rig, params):
    state = TrackState(run=TrackingRun.empty(2, 4, method="full", camera_names=rig.camera_names, labrig_version="t"),
                       coefs=rig.calibration.coefs, filter3d={p: KalmanCV(3, 3.0, 1.0) for p in range(4)},
                       filter2d={}, coasting=dict.fromkeys(range(4), 0), last_colour={},
                       lateral=LateralPrior(10.0, 0.05, enabled=True), kept=np.zeros((2, 4, 4), bool))
    for paw, y in ((0, REF_FAR), (1, -24.0), (2, REF_OWN), (3, -6.0)):
        state.lateral.seed(paw, np.array([y]), y)
    return SideResolver(params, "full", state)


@pytest.mark.parametrize("on", [True, False])
def test_the_side_resolver_judges_a_front_pair_against_the_other_front_paws_reference(pair, on):
    rig, _, ca, cb = pair
    res = _resolver(rig, TrackParams(lateral_sides=on))
    cands = {(0, 2): Candidates(ca, np.zeros(2), np.zeros((2, 3))), (1, 2): Candidates(cb, np.zeros(2), np.zeros((2, 3)))}
    ctx = PawContext(PRED, np.full(3, np.nan), (np.full(3, np.nan), np.full(3, np.nan)))
    ch = res.choose([0, 1], 2, cands, ctx, {0: False, 1: False})
    assert ch.xyz == pytest.approx(OWN if on else FAR, abs=0.2)
