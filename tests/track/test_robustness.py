"""The tracker's defences against distractors: colour consensus, one paw per place, paw height, collision direction."""
import numpy as np
import pytest

from labrig.calibrate.dlt import project
from labrig.track import collisions as col
from labrig.track.pipeline import TrackingSession, track_trial

from .synth import GREEN, SynthRig


@pytest.fixture(scope="module")
def rig():
    return SynthRig(n_frames=24)


def test_choose_pair_excludes_taken_points_and_impossible_heights(rig):
    L = rig.calibration.coefs[:2]
    X = np.array([10.0, -12.0, 4.0]); Y = X + [12.0, 0, 0]
    ca = np.array([project(L[0], X), project(L[0], Y)]); cb = np.array([project(L[1], X), project(L[1], Y)])
    s = np.zeros(2)
    ch = col.choose_pair(L, ca, cb, s, s, pred_xyz=X + 1)
    assert ch.xyz == pytest.approx(X, abs=0.2)
    # X is taken by the other paw of the side: the next-best pair (Y) wins
    ch = col.choose_pair(L, ca, cb, s, s, pred_xyz=X + 1, exclude=(X,), exclude_mm=5.0)
    assert ch.xyz == pytest.approx(Y, abs=0.2)
    # a ceiling below both points and a floor above the cross-matched ghost (Z < 0): nothing is a paw
    assert col.choose_pair(L, ca, cb, s, s, pred_xyz=X + 1, z_range=(0.0, 2.0)) is None


def test_a_click_beside_the_paw_gets_the_other_paws_colour(rig):
    lines = rig.init_csv().splitlines()
    # move camera 1's front-right click 14 px left, onto the green belt
    for k, line in enumerate(lines):
        if line.startswith("1,front_right,0,"):
            c, paw, f, x, y = line.split(",")
            lines[k] = f"{c},{paw},{f},{float(x) - 14:.2f},{y}"
    u, v = project(rig.calibration.coefs[0], rig.xyz[0, 0])
    assert np.all(rig.render_rgb(0, 0)[int(round(v)), int(round(u - 14))].astype(int) - GREEN < 30)
    run = track_trial(rig, "\n".join(lines) + "\n", method="slic3d")
    ev = [e for e in run.events if e["kind"] == "init_colour"]
    assert [(e["camera"], e["paws"]) for e in ev] == [("cam1", ["front_right"])]
    e = np.linalg.norm(run.xy[5:, 0, 0] - rig.uv[5:run.n_frames, 0, 0], axis=-1)
    assert np.all(e < 5.0)                                # tracks the pink paw, not the belt


def test_collision_direction_clamps_the_predicted_x_velocity(rig):
    ses = TrackingSession(rig, rig.init_csv(), method="full", templates=None)
    tr = ses._tr
    tr.kf3[0].x[3] = -4.0; tr.kf3[1].x[3] = 3.0          # front moving back, hind forward
    before = (tr.kf3[0].x[0], tr.kf3[1].x[0])
    pred3 = {p: tr.kf3[p].x[:3].copy() for p in range(4)}
    centre = {}
    tr._expected_direction(5, [0, 1], 0, 1, pred3, centre)
    assert tr.kf3[0].x[3] == 0.0 and tr.kf3[1].x[3] == 0.0
    assert tr.kf3[0].x[0] == pytest.approx(before[0] + 4.0) and tr.kf3[1].x[0] == pytest.approx(before[1] - 3.0)
    assert set(centre) == {(0, 0), (1, 0), (0, 1), (1, 1)}
    tr.kf3[0].x[3] = 2.0                                     # moving forward already: untouched
    tr._expected_direction(6, [0, 1], 0, 1, pred3, {})
    assert tr.kf3[0].x[3] == 2.0
