"""Lens distortion on top of the 11-parameter DLT: radial k1, k2 and tangential p1, p2.

Why this module exists: the DLT is a pinhole model; a real lens bends lines
(the simulator offers this too), and then no DLT fits the markers to the
noise floor. Per camera the model is the DLT followed by Brown's distortion
in the camera's normalised coordinates, the centre (cx, cy) and scale f
taken from the DLT's own intrinsics (RQ decomposition) and then held fixed:

    x = (u - cx) / f, y = (v - cy) / f, r^2 = x^2 + y^2       (u, v: the DLT's pixel)
    x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2)
    y_d = y (1 + k1 r^2 + k2 r^4) + p1 (r^2 + 2 y^2) + 2 p2 x y
    u_d = cx + f x_d,  v_d = cy + f y_d

which is OpenCV's model (distCoeffs k1, k2, p1, p2), so the anipose export
carries it. A camera's distortion is a (7,) row [cx, cy, f, k1, k2, p1, p2];
all-zero k's are the plain DLT. Reconstruction undistorts the observed
pixels (fixed-point inversion) and then solves the DLT as before.

Fitting it (and choosing it by leave-one-out) is labrig.calibrate.distortion's.
"""
from __future__ import annotations

import numpy as np

from labrig.errors import CalibrationError
from labrig.geometry.dlt import decompose_dlt, project

N_DIST = 7


def identity(L: np.ndarray) -> np.ndarray:
    """(7,) distortion row of a plain DLT (centre and scale from its intrinsics, no bending)."""
    try:
        K, _, _ = decompose_dlt(L)
        return np.array([K[0, 2], K[1, 2], 0.5 * (K[0, 0] + K[1, 1]), 0, 0, 0, 0], float)
    except CalibrationError:
        return np.array([0.0, 0.0, 1.0, 0, 0, 0, 0])


def is_plain(d) -> bool:
    return d is None or not np.any(np.asarray(d, float)[..., 3:])


def distort(uv: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Pixels (..., 2) of the ideal DLT -> the distorted pixels the camera sees."""
    d = np.asarray(d, float)
    cx, cy, f, k1, k2, p1, p2 = d
    x = (uv[..., 0] - cx) / f
    y = (uv[..., 1] - cy) / f
    r2 = x * x + y * y
    rad = 1 + k1 * r2 + k2 * r2 * r2
    xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([cx + f * xd, cy + f * yd], axis=-1)


def undistort(uv: np.ndarray, d: np.ndarray, iterations: int = 20) -> np.ndarray:
    """Inverse of :func:`distort` (fixed-point iteration; mild distortion). NaN stays NaN."""
    d = np.asarray(d, float)
    cx, cy, f, k1, k2, p1, p2 = d
    uv = np.asarray(uv, float)
    xd = (uv[..., 0] - cx) / f
    yd = (uv[..., 1] - cy) / f
    x, y = xd.copy(), yd.copy()
    for _ in range(iterations):
        r2 = x * x + y * y
        rad = 1 + k1 * r2 + k2 * r2 * r2
        x = (xd - 2 * p1 * x * y - p2 * (r2 + 2 * x * x)) / rad
        y = (yd - p1 * (r2 + 2 * y * y) - 2 * p2 * x * y) / rad
    return np.stack([cx + f * x, cy + f * y], axis=-1)


def project_distorted(L: np.ndarray, d, xyz: np.ndarray) -> np.ndarray:
    """One camera: world points (..., 3) -> pixels (..., 2) through the DLT and distortion d."""
    uv = project(L, xyz)
    return uv if is_plain(d) else distort(uv, d)


