"""Cameras: exact DLT, poses on the right sides, exact ellipsoid outlines."""
from __future__ import annotations

import numpy as np
import pytest

from labrig.geometry.dlt import project, reconstruct
from labrig.conventions import DEFAULT_CAMERA_NAMES, DEFAULT_CAMERA_SIDES
from labrig.sim.geometry import conic_value, default_cameras, ellipsoid_conics, look_at


def _volume_points(n=500, seed=1):
    rng = np.random.default_rng(seed)
    return rng.uniform([-120, -45, 0], [120, 45, 60], (n, 3))


def test_dlt_matches_pinhole_projection(rig):
    xyz = _volume_points()
    for cam in rig.cameras:
        np.testing.assert_allclose(project(cam.dlt, xyz), cam.project(xyz), atol=1e-6)
    np.testing.assert_allclose(rig.calibration.coefs, np.stack([c.dlt for c in rig.cameras]))


def test_calibration_reconstructs_exactly(rig):
    xyz = _volume_points(50)
    uv = np.stack([cam.project(xyz) for cam in rig.cameras], axis=1)
    got, res, _ = reconstruct(rig.calibration.coefs, uv)
    np.testing.assert_allclose(got, xyz, atol=1e-6)
    assert np.nanmax(res) < 1e-6


def test_cameras_sit_on_their_sides_and_see_the_animal(rig):
    assert rig.camera_names == list(DEFAULT_CAMERA_NAMES)
    assert rig.sides == list(DEFAULT_CAMERA_SIDES)
    for cam in rig.cameras:
        c = cam.centre
        assert (c[1] < 0) == (cam.side == "right")          # right side of the animal is -Y
        assert c[2] > 0                                      # above the belt, looking a little down
        u, v = cam.project(np.array([0.0, 0.0, 15.0]))
        assert 0.3 * cam.width < u < 0.7 * cam.width and 0.2 * cam.height < v < 0.8 * cam.height
    # The running direction (+X) goes right in the right-side cameras and left in the left ones.
    for cam in rig.cameras:
        du = cam.project(np.array([50.0, 0, 15]))[0] - cam.project(np.array([-50.0, 0, 15]))[0]
        assert (du > 0) == (cam.side == "right")


def test_ellipsoid_outline_is_exact():
    """A pixel is inside the projected conic iff its ray meets the ellipsoid."""
    cam = default_cameras()[0]
    rng = np.random.default_rng(3)
    A = np.array([[20.0, 3.0, 0.0], [0.0, 8.0, 2.0], [1.0, 0.0, 6.0]])
    c = np.array([5.0, -3.0, 15.0])
    C = ellipsoid_conics(cam.P, c, A)
    centre_uv = cam.project(c)
    uv = centre_uv + rng.uniform(-150, 150, (4000, 2))
    inside = conic_value(C, uv) <= 0
    # Ray/ellipsoid test in the ellipsoid's unit-sphere frame.
    Ainv = np.linalg.inv(A)
    d = (np.linalg.inv(cam.K) @ np.vstack([uv.T, np.ones(len(uv))])).T @ cam.R   # world directions
    o = Ainv @ (cam.centre - c)
    dd = d @ Ainv.T
    a = np.sum(dd * dd, 1)
    b = 2 * dd @ o
    cc = o @ o - 1
    hit = b * b - 4 * a * cc >= 0
    assert inside.sum() > 200 and (~inside).sum() > 200
    assert np.mean(inside == hit) == 1.0


def test_look_at_rejects_vertical_view():
    with pytest.raises(ValueError):
        look_at([0, 0, 100], [0, 0, 0])


def test_distortion_moves_points_but_dlt_stays_pinhole():
    cams = default_cameras(distortion=True)
    xyz = _volume_points(100)
    for cam in cams:
        d = np.linalg.norm(cam.project(xyz) - cam.project(xyz, distort=False), axis=1)
        assert 0.05 < d.max() < 15.0                         # mild
        np.testing.assert_allclose(project(cam.dlt, xyz), cam.project(xyz, distort=False), atol=1e-6)
