"""Issue 15: the far end of the object is predicted by a pinhole camera until 16 markers are known.

Six seeds at one end of the object (tuning scene 28, camera 3: seeds between x -16 and 96 mm on an
object from -96 to 96 mm). A DLT fitted to the 12-15 markers found near them extrapolated to the
other end 5-6 px off, where a circle of about the ball's size on the edge of its white stud and the
background lay near the prediction: 5 markers taken 6-9 px off, each bending the camera toward the
next (true-marker RMS 3.6 px). The 7-parameter pinhole (labrig.calibrate.seedcam) cannot bend that
way; finding.PREDICT_PINHOLE_BELOW is 16. The same with 8 px balls (scene 12, camera 1)."""
import dataclasses

import numpy as np
import pytest

from labrig.calibrate.finding import find_markers_scaled
from labrig.sim.lego_scenes import random_scene

from .scenes import benchmark_seeds


@pytest.mark.parametrize("seed, px, cam", [(28, 0, 3), (12, 8, 1)])
def test_the_far_end_is_not_taken_from_a_bent_camera(seed, px, cam):
    sc = random_scene(seed)
    if px:
        px_per_mm = float(np.median(sc.truth(0)["diameter_px"])) / sc.ball_diameter
        sc = dataclasses.replace(sc, ball_diameter=px / px_per_mm)
    t, seeds = benchmark_seeds(sc, cam, [seed, px])
    uv, _, _ = find_markers_scaled(sc.render(cam), sc.object_points, seeds)
    used = np.all(np.isfinite(uv), axis=1)
    err = np.linalg.norm(uv - t["uv"], axis=1)
    assert used[t["full"]].mean() >= 0.95
    assert not np.any(used & (err > 1.5)), np.round(err[used & (err > 1.5)], 1)
