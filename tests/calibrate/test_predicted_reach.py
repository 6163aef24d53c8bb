"""Issue 15 point 1, small balls: once a DLT predicts, a ball is taken only near its prediction.

Tuning scene 1284 (labrig.sim.lego_scenes.random_scene: yellow-white balls on black columns in
front of a light wall, light from the upper left) resized to 7 px as benchmarks/calibrate_objects.py
does. Beside each ball, on the wall, the outline finder also sees a ball-sized circle 3-5 px off
(the ball's lit edge on one side, the noise of the flat wall on the others, each ray's edge put at
the expected radius by its prior). The camera predicted those markers 0.1-0.6 px off, yet seven
such outlines were taken (the search is 3 px, the fit may end 1.7 px beyond), and they bent the
camera: 8 used markers 3-4.6 px off, the true markers reprojected 2.5 px RMS. Either change of
finding._grow_round alone passes this test (taking a ball only within reach of its prediction, or
looking for the best-predicted markers first); without both it fails (8 markers off)."""
import dataclasses

import numpy as np

from labrig.calibrate.finding import find_markers_scaled
from labrig.calibrate.predict import prediction_sd
from labrig.geometry.dlt import dlt_from_camera_matrix, project
from labrig.geometry.fit import fit_dlt
from labrig.sim.lego_scenes import random_scene

from tests.calibrate import synth


def test_a_circle_beside_a_well_predicted_ball_is_not_taken():
    sc = random_scene(1284)
    px_per_mm = float(np.median(sc.truth(0)["diameter_px"])) / sc.ball_diameter
    sc = dataclasses.replace(sc, ball_diameter=7.0 / px_per_mm)
    rng = np.random.default_rng(1284)                 # the seed draw of cameras 0 and 1
    for c in range(2):
        t = sc.truth(c)
        ids = rng.choice(np.flatnonzero(t["full"]), 6, replace=False)
        noise = rng.normal(0, 1.5, (6, 2))
        rng.normal(0, 1, (25, 2))
    seeds = np.full((25, 2), np.nan)
    seeds[ids] = t["uv"][ids] + noise
    uv, _, _ = find_markers_scaled(sc.render(1), sc.object_points, seeds, shaded=False)
    used = np.all(np.isfinite(uv), axis=1)
    err = np.linalg.norm(uv - t["uv"], axis=1)
    assert used.sum() >= 12
    assert not np.any(used & (err > 1.5)), np.round(err[used], 2)


def test_the_prediction_sd_grows_away_from_the_known_markers():
    """The spread is the fit's noise near the known markers and grows where the DLT extrapolates."""
    obj = synth.lego_object()
    L = dlt_from_camera_matrix(synth.camera_matrix(f=3200.0)[0])
    rng = np.random.default_rng(3)
    uv = project(L, obj) + rng.normal(0, 0.2, (len(obj), 2))
    known = obj[:, 0] < np.quantile(obj[:, 0], 0.6)               # the markers of one end
    seen = np.where(known[:, None], uv, np.nan)
    sd = prediction_sd(fit_dlt(obj, seen), obj, seen)
    assert 0.1 < np.median(sd[known]) < 0.4
    far = obj[:, 0] >= np.quantile(obj[:, 0], 0.9)
    assert sd[far].min() > 1.5 * np.median(sd[known])
