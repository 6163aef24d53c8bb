"""Issue 15: where a ball's outline search finds two circles, the one of the predicted size is the ball.

White balls ~10 px across on maroon columns with a green stud under each (tuning scene 46, camera 0):
the outline votes peak on a round highlight about 0.75 of the ball's radius, up and to the right of its
centre, with every ray on it. Kept, the ball was "no ball found" (0.75 of the predicted size) or, with
the lit-ball model, 2 px off: 70% of the camera's balls found. Once the DLT predicts a ball's size
(look's radius_sd), a fit of that size (within ball_finder.SIZED) with at least SIZED_SUPPORT of the
edges replaces a first fit that is not of it, and the outline is also fitted from the prediction."""
import numpy as np
import pytest

from labrig.calibrate.ball_finder import as_float_rgb
from labrig.calibrate.look import look
from labrig.sim.lego_scenes import random_scene

from .scenes import search_camera


@pytest.fixture(scope="module")
def scene46():
    sc = random_scene(46)
    return sc, as_float_rgb(sc.render(0)), sc.truth(0)


@pytest.mark.parametrize("m", [0, 12, 15, 17, 21])
def test_the_ball_of_the_predicted_size_is_taken_not_its_highlight(scene46, m):
    sc, img, t = scene46
    r = 0.98 * t["diameter_px"][m] / 2                  # the DLT's prediction: 2% small, as in the search
    b = look(img, t["uv"][m] + [0.1, -0.1], r, 3.0)
    assert b.status == "ok"
    assert np.linalg.norm(b.centre - t["uv"][m]) < 0.5, (b.centre - t["uv"][m], b.radius, r)
    assert abs(b.radius / r - 1) < 0.1


def test_the_camera_finds_its_balls():
    """The whole search (6 seeds clicked 1.5 px off, drawn as the tuning evaluation draws them)."""
    share, off = search_camera(random_scene(46), 0, [46, 0])
    assert share >= 0.95
    assert not len(off)
