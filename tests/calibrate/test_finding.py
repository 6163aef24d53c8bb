"""Point 1 of issue 15: markers found at their predicted size, on objects the old detector misses."""
import numpy as np
import pytest

from labrig.calibrate.finding import find_markers_scaled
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
    uv, status, info = find_markers_scaled(img, sc.object_points, _seeds(t, np.random.default_rng(0)))
    used = np.all(np.isfinite(uv), axis=1)
    assert used[t["full"]].mean() >= 0.95
    err = uv[used] - t["uv"][used]
    assert np.abs(err).max() < 1.5 and np.sqrt(np.mean(err ** 2)) < 0.35
    assert np.all(np.abs(err.mean(axis=0)) < 0.15)                        # no pull to the lit side
    assert abs(info["diameter_mm"][0] - sc.ball_diameter) < 0.25          # estimated from the seeds
    assert all(s in ("marked+snapped", "found") or s in ("outside image", "occluded", "no ball found",
                                                          "rejected by leave-one-out") for s in status)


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
    from labrig.calibrate.balls import as_float_rgb, find_ball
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
    from labrig.calibrate.finding import sphere_offset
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


def _synthetic_camera(missing=()):
    """(image, object, true uv, diameter mm) of one synthetic camera: 25 white balls of ~5 px radius."""
    from labrig.calibrate.finding import px_per_mm
    from labrig.geometry.dlt import dlt_from_camera_matrix, project
    from tests.calibrate.synth import ball_radii, lego_object, render_balls, rig_matrices

    L = dlt_from_camera_matrix(rig_matrices()[0])
    obj = lego_object()
    uv = project(L, obj)
    r = ball_radii(L, obj)
    shown = uv.copy()
    shown[list(missing)] = np.nan
    img = render_balls(shown, r, rng=np.random.default_rng(1))
    return img, obj, uv, 2.0 * r / px_per_mm(L, obj)


def test_a_seed_snapped_off_its_ball_is_looked_for_again_at_the_prediction():
    """finding._check_snapped: a seed that snapped 3 px off its ball (a column edge, a neighbour)
    is not where the camera fitted on every other marker puts it: it is found again there."""
    from labrig.calibrate.balls import as_float_rgb
    from labrig.calibrate.finding import _check_snapped

    img, obj, true, diam = _synthetic_camera()
    m = 7
    uv = true + np.random.default_rng(2).normal(0, 0.05, true.shape)
    uv[m] = true[m] + [2.5, -1.5]
    status = ["found"] * 25
    status[m] = "marked+snapped"
    radius = np.full(25, 5.0)
    _check_snapped(as_float_rgb(img), obj, uv.copy(), uv, radius, status, diam, (img.shape[1], img.shape[0]))
    assert status[m] == "marked+snapped"
    assert np.linalg.norm(uv[m] - true[m]) < 0.3


def test_a_seed_with_no_ball_is_not_used():
    """finding._check_snapped: a seed clicked where no ball is found (kept as "marked" at the click,
    1-3 px off) is dropped once the other markers give a camera and no ball is at its prediction."""
    from labrig.calibrate.balls import as_float_rgb
    from labrig.calibrate.finding import _check_snapped

    m = 11
    img, obj, true, diam = _synthetic_camera(missing=[m])
    uv = true + np.random.default_rng(3).normal(0, 0.05, true.shape)
    uv[m] = true[m] + [0.8, -0.6]
    status = ["found"] * 25
    status[m] = "marked"
    radius = np.full(25, 5.0)
    _check_snapped(as_float_rgb(img), obj, uv.copy(), uv, radius, status, diam, (img.shape[1], img.shape[0]))
    assert status[m] == "no ball found"
    assert np.all(np.isnan(uv[m]))
    assert all(s == "found" for k, s in enumerate(status) if k != m)


def test_shading_bias_of_found_centres_is_taken_off():
    """labrig.calibrate.shading: balls lit from one side; the outline finder's centres sit ~0.09 px
    towards one side in y (the shaded limb moves the blurred edges), the same for every ball, a bias
    a DLT fit passes on whole. With the shading model's offset taken off they are within 0.03 px."""
    from labrig.calibrate.balls import as_float_rgb, find_ball
    from labrig.calibrate.finding import sphere_offset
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
