"""Issue 15: the far end of the object is predicted by a pinhole camera until 16 markers are known.

Six seeds at one end of the object (tuning scene 28, camera 3: seeds between x -16 and 96 mm on an
object from -96 to 96 mm). A DLT fitted to the 12-15 markers found near them extrapolated to the
other end 5-6 px off, where a circle of about the ball's size on the edge of its white stud and the
background lay near the prediction: 5 markers taken 6-9 px off, each bending the camera toward the
next (true-marker RMS 3.6 px). The 7-parameter pinhole (labrig.calibrate.seedcam) cannot bend that
way; finding.PREDICT_PINHOLE_BELOW is 16. The same with 8 px balls (scene 12, camera 1)."""
import numpy as np
import pytest

from labrig.sim.lego_scenes import random_scene

from .scenes import resized, search_camera


@pytest.mark.parametrize("seed, px, cam", [(28, 0, 3), (12, 8, 1)])
def test_the_far_end_is_not_taken_from_a_bent_camera(seed, px, cam):
    share, off = search_camera(resized(seed, px) if px else random_scene(seed), cam, [seed, px])
    assert share >= 0.95
    assert not len(off), np.round(off, 1)
