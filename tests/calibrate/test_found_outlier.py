"""Issue 15 point 1: a ball found off its centre must not cost the seeds that were right.

A ball found early, from the seeds' pinhole camera (whose tolerance is 0.3 radius), can sit a few
px off (half hidden: tuning scene 4 at 47 px, cam 1, 3.4 px). The seeds are checked at the end
against the camera of every other marker; with that ball still in it, the camera was bent and
well-snapped seeds were dropped (there 4 of 11 whole balls). Leave-one-out now drops the off ball
before the seeds are checked."""
import numpy as np

from labrig.calibrate.finding import find_markers_scaled
from labrig.geometry.dlt import dlt_from_camera_matrix, project

from tests.calibrate import synth


def test_an_off_ball_does_not_drop_the_seeds():
    obj = synth.lego_object()
    uv = project(dlt_from_camera_matrix(synth.camera_matrix(f=3200.0)[0]), obj)   # balls 26+ px apart
    rng = np.random.default_rng(0)
    bad = 1
    drawn = uv.copy()
    d = rng.normal(0, 1, 2)
    drawn[bad] += 2.7 * d / np.linalg.norm(d)                 # the ball is drawn 2.7 px off its marker
    img = synth.render_balls(drawn, radius=10.0, rng=rng)
    ids = rng.choice([m for m in range(25) if m != bad], 6, replace=False)
    seeds = np.full((25, 2), np.nan)
    seeds[ids] = uv[ids] + rng.normal(0, 1.5, (6, 2))
    found, status, info = find_markers_scaled(img, obj, seeds, shaded=False)
    good = np.arange(25) != bad
    assert status[bad] == "rejected by leave-one-out"
    # a marker not used has no ball's radius and no model's centre in what the finder reports
    unknown = ~np.all(np.isfinite(found), axis=1)
    assert np.all(np.isnan(info["radius_px"][unknown])) and not info["by_model"][unknown].any()
    assert np.all(np.isfinite(found[good])), [(m, status[m]) for m in np.flatnonzero(good) if status[m] not in
                                              ("found", "marked+snapped")]
    assert np.abs(found[good] - uv[good]).max() < 0.5
