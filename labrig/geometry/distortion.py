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
pixels (fixed-point inversion) and then solves the DLT as before. The maths
and the coefficients that carry the model everywhere (LensDLT) are in
labrig.geometry.lens.

Fitting it (and choosing it by leave-one-out) is labrig.calibrate.distortion's.
"""
from __future__ import annotations

import numpy as np

from labrig.errors import CalibrationError
from labrig.geometry.dlt import decompose_dlt, project
from labrig.geometry.lens import N_DIST, distort, is_plain, undistort

__all__ = ["N_DIST", "distort", "identity", "is_plain", "project_distorted", "undistort"]


def identity(L: np.ndarray) -> np.ndarray:
    """(7,) distortion row of a plain DLT (centre and scale from its intrinsics, no bending)."""
    try:
        K, _, _ = decompose_dlt(L)
        return np.array([K[0, 2], K[1, 2], 0.5 * (K[0, 0] + K[1, 1]), 0, 0, 0, 0], float)
    except CalibrationError:
        return np.array([0.0, 0.0, 1.0, 0, 0, 0, 0])


def project_distorted(L: np.ndarray, d, xyz: np.ndarray) -> np.ndarray:
    """One camera: world points (..., 3) -> pixels (..., 2) through the DLT and distortion d."""
    uv = project(L, xyz)
    return uv if is_plain(d) else distort(uv, d)


