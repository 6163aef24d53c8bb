"""Point 1 of issue 15: markers found at their predicted size, on objects the old detector misses."""
import numpy as np
import pytest

from labrig.calibrate.finding import UNFOUND, find_markers_scaled
from labrig.calibrate.markers import detect_balls, match_markers
from labrig.sim.lego_scenes import white_on_grey


@pytest.fixture(scope="module")
def scene():
    sc = white_on_grey(seed=3)           # 1.8 mm white balls on light-grey columns, light from one side
    return sc, sc.render(0), sc.truth(0)


def _seeds(truth, rng):
    seeds = np.full((25, 2), np.nan)
    ids = rng.choice(np.flatnonzero(truth["full"]), 6, replace=False)
    seeds[ids] = truth["uv"][ids] + rng.normal(0, 1.5, (6, 2))           # sloppy clicks
    return seeds


def test_white_balls_on_light_grey_are_found_unbiased(scene):
    sc, img, t = scene
    assert 8 < np.median(t["diameter_px"]) < 12                           # the 8-12 px balls
    # without the shading step (4x slower, and not what this tests: its own test is below)
    uv, status, info = find_markers_scaled(img, sc.object_points, _seeds(t, np.random.default_rng(0)), shaded=False)
    used = np.all(np.isfinite(uv), axis=1)
    assert used[t["full"]].mean() >= 0.95
    err = uv[used] - t["uv"][used]
    assert np.abs(err).max() < 1.5 and np.sqrt(np.mean(err ** 2)) < 0.35
    assert np.all(np.abs(err.mean(axis=0)) < 0.15)                        # no pull to the lit side
    assert abs(info["diameter_mm"][0] - sc.ball_diameter) < 0.25          # estimated from the seeds
    assert all(s in ("marked+snapped", "found") or s in UNFOUND for s in status)


def test_the_global_detector_misses_them(scene):
    """The old path (blob detector + nearest-detection naming) on the same image: the case the
    issue reported, kept as the contrast that the test above fails without point 1."""
    sc, img, t = scene
    found, _ = match_markers(sc.object_points, _seeds(t, np.random.default_rng(0)), detect_balls(img),
                             (img.shape[1], img.shape[0]))
    ok = np.all(np.isfinite(found), axis=1) & (np.linalg.norm(found - t["uv"], axis=1) < 1.0)
    assert ok[t["full"]].mean() < 0.8


def test_ball_centres_are_not_pulled_to_the_lit_side():
    """Issue 15: centres sat 0.2-0.35 px towards the lit side (the edge's sub-pixel peak was taken
    on edge x radius prior, which pulls it to the expected radius about the current centre, and the
    rays' smoothing moved the shaded rim). A tuning scene lit from above: per-camera mean error
    (the bias a DLT fit passes on whole) and spread of every whole ball's centre."""
    from labrig.calibrate.ball_finder import as_float_rgb, find_ball
    from labrig.sim.lego_scenes import random_scene

    sc = random_scene(7)                                  # 6.5 mm balls, ~19 px radius, tuning seed
    rng = np.random.default_rng(0)
    for c in (0, 2):
        img, t = as_float_rgb(sc.render(c)), sc.truth(c)
        err = []
        for m in np.flatnonzero(t["full"]):
            r = 0.5 * t["diameter_px"][m]
            b = find_ball(img, t["uv"][m] + rng.normal(0, 0.1 * r, 2), r * (1 + rng.normal(0, 0.02)),
                          search=0.5 * r, radius_sd=0.12)
            assert b.status == "ok"
            err.append(b.centre - t["uv"][m])
        err = np.array(err)
        assert np.all(np.abs(err.mean(axis=0)) < 0.1), err.mean(axis=0)
        assert np.sqrt(np.mean((err - err.mean(axis=0)) ** 2)) < 0.15


def test_sphere_outline_offset_matches_the_silhouette():
    """finding.sphere_offset against the silhouette of the sphere traced ray by ray."""
    from labrig.calibrate.apparent import sphere_offset
    from labrig.sim.lego_scenes import LegoScene

    cam = LegoScene().cameras()[0]
    obj = np.array([[-60.0, -20, 5], [0, 0, 20], [70, 25, 35]])
    off = sphere_offset(cam.dlt, obj, np.full(3, 9.0))
    for X, o in zip(obj, off):
        C = cam.R @ X + cam.t
        d = np.linalg.norm(C)
        c = C / d
        sa = 4.5 / d
        a = np.cross(c, [0, 0, 1.0])
        a /= np.linalg.norm(a)
        b = np.cross(c, a)
        th = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
        rays = np.sqrt(1 - sa * sa) * c + sa * (np.cos(th)[:, None] * a + np.sin(th)[:, None] * b)
        px = (rays @ cam.K.T)[:, :2] / (rays @ cam.K.T)[:, 2:]
        centre = 0.5 * (px.max(axis=0) + px.min(axis=0))   # an ellipse is centred in its bounding box
        np.testing.assert_allclose(cam.project(X[None])[0] + o, centre, atol=2e-3)
    assert np.abs(off).max() > 0.01                 # not zero on the rig


def _synthetic_camera(missing=(), moved=None):
    """(image, object, true uv, diameter mm) of one synthetic camera: 25 white balls of ~5 px radius
    (moved: {marker: px offset} balls drawn off their marker)."""
    from labrig.calibrate.apparent import px_per_mm
    from labrig.geometry.dlt import dlt_from_camera_matrix, project
    from tests.calibrate.synth import ball_radii, lego_object, render_balls, rig_matrices

    L = dlt_from_camera_matrix(rig_matrices()[0])
    obj = lego_object()
    uv = project(L, obj)
    r = ball_radii(L, obj)
    shown = uv.copy()
    shown[list(missing)] = np.nan
    for m, d in (moved or {}).items():
        shown[m] += d
    img = render_balls(shown, r, rng=np.random.default_rng(1))
    return img, obj, uv, 2.0 * r / px_per_mm(L, obj)


def _check_one_seed(m, seed_status, offset, rng_seed, missing=(), moved=None):
    """finding._check_snapped on the synthetic camera, every marker found (0.05 px noise) but
    seed m, of status seed_status, ``offset`` px off its ball: (true uv, uv, status) after it."""
    from labrig.calibrate.ball_finder import as_float_rgb
    from labrig.calibrate.finding import _check_snapped
    from labrig.calibrate.marker_state import Markers

    img, obj, true, diam = _synthetic_camera(missing=missing, moved=moved)
    uv = true + np.random.default_rng(rng_seed).normal(0, 0.05, true.shape)
    uv[m] = true[m] + offset
    status = ["found"] * 25
    status[m] = seed_status
    mk = Markers(uv, np.full(25, 5.0), status, np.zeros(25, bool), np.zeros(25, bool))
    _check_snapped(as_float_rgb(img), obj, mk, diam, (img.shape[1], img.shape[0]))
    return true, mk.uv, mk.status


def test_a_seed_snapped_off_its_ball_is_looked_for_again_at_the_prediction():
    """finding._check_snapped: a seed that snapped 3 px off its ball (a column edge, a neighbour)
    is not where the camera fitted on every other marker puts it: it is found again there."""
    m = 7
    true, uv, status = _check_one_seed(m, "marked+snapped", [2.5, -1.5], rng_seed=2)
    assert status[m] == "marked+snapped"
    assert np.linalg.norm(uv[m] - true[m]) < 0.3


def test_a_seed_with_no_ball_is_not_used():
    """finding._check_snapped: a seed clicked where no ball is found (kept as "marked" at the click,
    1-3 px off) is dropped once the other markers give a camera and no ball is at its prediction."""
    m = 11
    true, uv, status = _check_one_seed(m, "marked", [0.8, -0.6], rng_seed=3, missing=[m])
    assert status[m] == "no ball found"
    assert np.all(np.isnan(uv[m]))
    assert all(s == "found" for k, s in enumerate(status) if k != m)


def test_a_ball_too_far_from_its_prediction_says_so():
    """Issue 15 point 3: a ball of the right size is there, but 2 px from where the camera of the
    other markers (0.05 px apart from theirs) puts it: not used, and the report says why ("too far
    from its prediction", not "no ball found", which would send the user looking for a missing ball)."""
    from labrig.calibrate.finding import TOO_FAR, UNFOUND

    m, off = 7, np.array([1.6, -1.2])
    true, uv, status = _check_one_seed(m, "marked+snapped", off, rng_seed=2, moved={m: off})
    assert status[m] == TOO_FAR == "too far from its prediction" and TOO_FAR in UNFOUND
    assert np.all(np.isnan(uv[m]))
    # a ball that is not there at all is still "no ball found"
    assert _check_one_seed(11, "marked", [0.8, -0.6], rng_seed=3, missing=[11])[2][11] == "no ball found"


def test_shading_bias_of_found_centres_is_taken_off():
    """labrig.calibrate.shading: balls lit from one side; the outline finder's centres sit ~0.09 px
    towards one side in y (the shaded limb moves the blurred edges), the same for every ball, a bias
    a DLT fit passes on whole. With the shading model's offset taken off they are within 0.03 px."""
    from labrig.calibrate.ball_finder import as_float_rgb, find_ball
    from labrig.calibrate.apparent import sphere_offset
    from labrig.calibrate.shading import shading_offset
    from labrig.sim.lego_scenes import random_scene

    sc = random_scene(8)                                  # tuning seed: ~20 px yellow balls, blur 1.15 px
    cam, t = sc.cameras()[0], sc.truth(0)
    img = as_float_rgb(sc.render(0))
    outline_centre = t["uv"] + sphere_offset(cam.dlt, sc.object_points, np.full(25, sc.ball_diameter))
    raw, corrected = [], []
    for m in np.flatnonzero(t["full"])[::2]:
        b = find_ball(img, outline_centre[m] + 0.5, 0.5 * t["diameter_px"][m], 3.0, radius_sd=0.12)
        assert b.status == "ok"
        raw.append(b.centre - outline_centre[m])
        corrected.append(b.centre - shading_offset(img, b.centre, b.radius).offset - outline_centre[m])
    assert abs(np.mean(raw, axis=0)[1]) > 0.05            # the scene does show the bias
    assert np.all(np.abs(np.mean(corrected, axis=0)) < 0.03), np.mean(corrected, axis=0)


def _seeds_at_whole_balls(truth, rng, n=6):
    seeds = np.full((25, 2), np.nan)
    ids = rng.choice(np.flatnonzero(truth["full"]), n, replace=False)
    seeds[ids] = truth["uv"][ids] + rng.normal(0, 1.5, (n, 2))
    return seeds


@pytest.mark.parametrize("seed, cam, why", [(5, 2, "6 px yellow balls on the larger outline of their studs"),
                                            (1284, 0, "light-yellow balls on black columns, dim: the lit cap")])
def test_ball_size_from_the_seeds(seed, cam, why):
    """finding.seed_diameter: the ball, neither the stud under a small ball (the largest outline
    used to win: 1.3-2x too large) nor the lit cap of a ball lit from one side on a dark column
    (0.7x). Tuning scenes; the seeds' camera is the exact one, so the size alone is tested."""
    from labrig.calibrate.ball_finder import as_float_rgb
    from labrig.calibrate.apparent import px_per_mm
    from labrig.calibrate.finding import seed_diameter
    from labrig.sim.lego_scenes import random_scene

    sc = random_scene(seed)
    t = sc.truth(cam)
    seeds = _seeds_at_whole_balls(t, np.random.default_rng(0))
    scale = px_per_mm(sc.cameras()[cam].dlt, sc.object_points)
    d = seed_diameter(as_float_rgb(sc.render(cam)), seeds, scale)
    assert abs(d / sc.ball_diameter - 1.0) < 0.15, (why, d, sc.ball_diameter)


def test_small_balls_are_found():
    """6 px balls (tuning scene 5, blur 1.3 px, each on a stud 2x its size): from 6 seeds every
    whole ball is found, none taken for a neighbour or a stud (before: 62%, 11 of them wrong)."""
    from labrig.sim.lego_scenes import random_scene

    sc = random_scene(5)
    rng = np.random.default_rng(5)
    _seeds_at_whole_balls(sc.truth(0), rng)          # the benchmark's draws: camera 2's seeds
    rng.normal(0, 1, (25, 2))
    t = sc.truth(1)
    assert np.median(t["diameter_px"]) < 7
    uv, _, _ = find_markers_scaled(sc.render(1), sc.object_points, _seeds_at_whole_balls(t, rng), shaded=False)
    used = np.all(np.isfinite(uv), axis=1)
    err = np.linalg.norm(uv - t["uv"], axis=1)
    assert used[t["full"]].mean() >= 0.95
    assert not np.any(used & (err > 1.5))
