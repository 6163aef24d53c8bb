"""The tracker's defences against distractors: colour consensus, one paw per place, paw height, collision direction."""
import numpy as np
import pytest

from labrig.geometry.dlt import project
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
    tr.filter3d[0].x[3] = -4.0; tr.filter3d[1].x[3] = 3.0          # front moving back, hind forward
    before = (tr.filter3d[0].x[0], tr.filter3d[1].x[0])
    pred3 = {p: tr.filter3d[p].x[:3].copy() for p in range(4)}
    centre = {}
    tr.guide.expected_direction([0, 1], 0, 1, tr.filter3d, pred3, centre)
    assert tr.filter3d[0].x[3] == 0.0 and tr.filter3d[1].x[3] == 0.0
    assert tr.filter3d[0].x[0] == pytest.approx(before[0] + 4.0) and tr.filter3d[1].x[0] == pytest.approx(before[1] - 3.0)
    assert set(centre) == {(0, 0), (1, 0), (0, 1), (1, 1)}
    tr.filter3d[0].x[3] = 2.0                                     # moving forward already: untouched
    tr.guide.expected_direction([0, 1], 0, 1, tr.filter3d, pred3, {})
    assert tr.filter3d[0].x[3] == 2.0


def test_choose_pair_rejects_a_pair_at_the_wrong_lateral_depth(rig):
    L = rig.calibration.coefs[:2]
    X = np.array([10.0, -12.0, 4.0]); far = np.array([10.0, 8.0, 4.0])   # the other side's paw, 20 mm across
    ca = np.array([project(L[0], far), project(L[0], X)]); cb = np.array([project(L[1], far), project(L[1], X)])
    s = np.array([0.0, 0.5])                                              # the far paw scores better
    assert col.choose_pair(L, ca, cb, s, s, pred_xyz=(X + far) / 2).xyz == pytest.approx(far, abs=0.2)
    ch = col.choose_pair(L, ca, cb, s, s, pred_xyz=(X + far) / 2, lateral=(-12.0, 10.0))
    assert ch.xyz == pytest.approx(X, abs=0.2)
    assert col.choose_pair(L, ca[:1], cb[:1], s[:1], s[:1], pred_xyz=far, lateral=(-12.0, 10.0)) is None


def test_the_lateral_reference_anchors_one_camera_views_and_holds_the_filter(rig):
    ses = TrackingSession(rig, rig.init_csv(), method="full", templates=None)
    tr = ses._tr
    y0 = float(tr.run.xyz[ses.next_frame - 1, 0, 1])
    assert tr.lateral.reference[0] == pytest.approx(y0, abs=1.0)                    # from the initial 3D positions
    L0 = tr.coefs[0]
    true = tr.run.xyz[ses.next_frame - 1, 0].astype(float)
    drifted = true + [0.0, 25.0, 0.0]                                  # the filter ran off along the ray
    uv = project(L0, true)
    naive = col.ray_point(L0, uv, drifted)
    anchored = col.ray_point(L0, uv, tr.lateral.anchored(0, drifted))
    assert abs(naive[1] - true[1]) > 15.0                              # a side camera cannot see depth
    assert np.linalg.norm(anchored - true) < 3.0
    tr.filter3d[0].x[1] = y0 + 40.0; tr.filter3d[0].x[4] = 5.0
    tr.lateral.hold(0, tr.filter3d[0])
    assert tr.filter3d[0].x[1] == pytest.approx(y0 + tr.params.lateral_tol_mm, abs=1.0) and tr.filter3d[0].x[4] == 0.0
    off = TrackingSession(rig, rig.init_csv(), method="full", templates=None, params={"lateral_tol_mm": None})._tr
    assert off.lateral.anchored(0, drifted) is drifted and off.lateral.gate(0) is None


def test_a_candidate_on_the_far_sides_paw_is_dropped(rig):
    from labrig.track.detect import Candidates
    from labrig.track.priors import drop_far_paws
    from labrig.track.windows import far_positions
    tr = TrackingSession(rig, rig.init_csv(), method="full", templates=None)._tr
    n = 5
    cams, paws = tr.pairs["right"], tuple(tr.side_paws["right"])
    pred3 = {p: tr.filter3d[p].x[:3].copy() for p in range(4)}
    far_uv = project(tr.coefs[cams[0]], pred3[2])                       # front_left seen by a right camera
    centre = {(c, p): project(tr.coefs[c], pred3[p]) for c in cams for p in paws}
    own = centre[cams[0], paws[0]]
    cands = {(c, p): Candidates(np.array([far_uv + 2.0, own + 1.0]), np.array([0.1, 0.4]), np.zeros((2, 3)))
             for c in cams for p in paws}
    assert np.linalg.norm(far_uv - own) > 20.0
    drop_far_paws(tr.coefs, cams, paws, cands, centre, far_positions(tr.run, n, paws, pred3), tr.params.far_paw_px)
    kept = cands[cams[0], paws[0]]
    assert kept.n == 1 and kept.uv[0] == pytest.approx(own + 1.0)
    assert kept.score[0] == pytest.approx(0.4)
