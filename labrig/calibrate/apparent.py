"""Where and how large a ball looks through a fitted DLT: its local scale and its outline's centre.

Why this module exists: the marker finder (labrig.calibrate.finding) predicts each ball's
apparent size from the camera's local scale, and takes off the small offset between a
sphere's projected centre and the centre of its outline; both are pure geometry of the
fitted camera, kept apart from the finding.
"""
from __future__ import annotations

import numpy as np

from labrig.geometry.dlt import decompose_dlt, project
from labrig.errors import CalibrationError


def px_per_mm(L: np.ndarray, xyz: np.ndarray, eps: float = 0.1) -> np.ndarray:
    """(M,) local image scale (px per mm, geometric mean of the two singular values of the
    projection's Jacobian): a ball of diameter D mm looks D * scale px across."""
    xyz = np.asarray(xyz, float)
    base = project(L, xyz)
    J = np.stack([(project(L, xyz + eps * e) - base) / eps for e in np.eye(3)], axis=-1)   # (M, 2, 3)
    s = np.linalg.svd(J, compute_uv=False)
    return np.sqrt(s[:, 0] * s[:, 1])


def sphere_offset(L: np.ndarray, obj: np.ndarray, diameter_mm: np.ndarray) -> np.ndarray:
    """(M, 2) px from the projected centre of each ball to the centre of its outline.

    A sphere's outline in a perspective image is an ellipse whose centre lies a little farther
    from the principal point than the projection of the sphere's centre: for the centre at
    camera coordinates (X, Y, Z) and radius R, at (X, Y) Z / (Z^2 - R^2) instead of (X, Y) / Z
    (normalised). That is ~0.05 px on the rig's 20 px balls near the image edge: small, but the
    finder is below 0.1 px and the DLT cannot absorb it. (K, R, t from the fitted DLT.)"""
    try:
        K, Rm, t = decompose_dlt(L)
    except CalibrationError:
        return np.zeros((len(obj), 2))
    C = np.asarray(obj, float) @ Rm.T + t
    z = C[:, 2:]
    R2 = (0.5 * np.asarray(diameter_mm, float)[:, None]) ** 2
    ok = np.isfinite(R2[:, 0]) & (z[:, 0] ** 2 > 4 * R2[:, 0])
    dn = np.where(ok[:, None], C[:, :2] * z / np.where(ok[:, None], z * z - R2, 1.0) - C[:, :2] / z, 0.0)
    return dn @ K[:2, :2].T
