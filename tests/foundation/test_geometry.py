"""RigCalibration carries the rig's geometry: sides, pairs, project and reconstruct."""
import numpy as np
import pytest

from labrig.conventions import default_camera_sides
from labrig.errors import CalibrationError
from labrig.geometry.calibration import RigCalibration
from labrig.geometry.dlt import dlt_from_camera_matrix


def _cal(**kw):
    coefs = []
    for c in range(4):
        ang = 0.3 * (c - 1.5)
        R = np.array([[np.cos(ang), 0, np.sin(ang)], [0, 1, 0], [-np.sin(ang), 0, np.cos(ang)]])
        K = np.array([[800.0, 0, 320], [0, 800, 240], [0, 0, 1]])
        P = K @ np.hstack([R, np.array([[10.0 * c], [0], [500]])])
        coefs.append(dlt_from_camera_matrix(P))
    return RigCalibration(np.array(coefs), ["cam1", "cam2", "cam3", "cam4"], (640, 480), **kw)


def test_sides_default_once_and_survive_the_dict_form():
    cal = _cal()
    assert cal.camera_sides == ["right", "right", "left", "left"] == default_camera_sides(4)
    assert cal.cameras_on("left") == [2, 3] and cal.pairs() == [(0, 1), (2, 3)]
    other = _cal(sides=["left", "right", "right", "left"])
    back = RigCalibration.from_json(other.to_json())
    assert back.camera_sides == ["left", "right", "right", "left"] and back.pairs() == [(1, 2), (0, 3)]
    assert other.subset(["cam4", "cam2"]).camera_sides == ["left", "right"]
    assert default_camera_sides(5) == ["right", "right", "right", "left", "left"]


def test_bad_sides_are_a_calibration_error():
    with pytest.raises(CalibrationError, match="camera sides"):
        _cal(sides=["right", "up", "left", "left"])
    with pytest.raises(CalibrationError, match="camera sides"):
        _cal(sides=["right"])


def test_project_then_reconstruct_is_the_identity():
    cal = _cal()
    xyz = np.array([[1.0, 2.0, 3.0], [-20.0, 5.0, 40.0]])
    uv = cal.project(xyz)
    assert uv.shape == (2, 4, 2)
    back, residual, reproj = cal.reconstruct(uv)
    assert np.allclose(back, xyz, atol=1e-6) and np.all(residual < 1e-6)
