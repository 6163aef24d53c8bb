"""What a fitted camera predicts about a marker it has not seen yet: its apparent size, where its
outline's centre lies, and how far off that prediction may be.

Why this module exists: the marker finder (labrig.calibrate.finding) looks for each ball where the
camera of the markers known so far puts it. A prediction is only as good as that camera: markers
near the known ones are predicted to ~0.2 px, the far end of the object (an extrapolation) several
px off. A ball-sized outline found 3-5 px from a sure prediction is not that ball (tuning scene 1284
at 7 px, camera 1: a circle on the light wall beside the ball, seven such, which bent the camera),
and a marker the camera does not yet put within the search is better looked for after a refit.
"""
from __future__ import annotations

import cv2
import numpy as np

from labrig.errors import CalibrationError
from labrig.geometry.dlt import decompose_dlt, dlt_from_camera_matrix, project
from labrig.geometry.fit import dlt_jacobian, marker_errors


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


def _pinhole_jacobian(L: np.ndarray, obj: np.ndarray) -> np.ndarray:
    """(M, 2, 7) derivative of the projections with respect to the pinhole's log focal length,
    rotation vector and translation (square pixels, the principal point fixed where L has it)."""
    K, R, t = decompose_dlt(L)
    f = float(np.sqrt(K[0, 0] * K[1, 1]))
    p0 = np.r_[np.log(f), cv2.Rodrigues(R)[0].ravel(), t]

    def proj(p):
        Kp = np.array([[np.exp(p[0]), 0, K[0, 2]], [0, np.exp(p[0]), K[1, 2]], [0, 0, 1.0]])
        return project(dlt_from_camera_matrix(Kp @ np.c_[cv2.Rodrigues(p[1:4])[0], p[4:7]]), obj)

    base = proj(p0)
    steps = np.r_[1e-6, np.full(3, 1e-6), np.full(3, 1e-6 * max(1.0, float(np.linalg.norm(t))))]
    return np.stack([(proj(p0 + h * e) - base) / h for h, e in zip(steps, np.eye(7))], axis=-1)


def prediction_sd(L: np.ndarray, obj: np.ndarray, uv: np.ndarray, pinhole: bool = False) -> np.ndarray:
    """(M,) px, per axis: how far the camera L fitted on the known markers uv (NaN = unknown) may
    put each marker off its true image position: s * sqrt(1 + tr(J_m (J^T J)^-1 J_m^T) / 2), J the
    camera's Jacobian (the 11-parameter DLT's, or the 7 of labrig.calibrate.seedcam's pinhole) at
    the known markers and s the fit's noise, robustly (the median absolute residual, for the
    parameters' share: a wrong ball among the known ones must not widen every other marker's
    tolerance; one 3.8 px off among 12 made it 2.8 px). Infinite when the fit has no spare
    degrees of freedom."""
    obj = np.asarray(obj, float)
    known = np.all(np.isfinite(uv), axis=1)
    n, k = int(known.sum()), 7 if pinhole else 11
    if 2 * n <= k:
        return np.full(len(obj), np.inf)
    e = marker_errors(L, obj, uv)[known]
    s = 1.4826 * float(np.median(np.abs(e))) * np.sqrt(2 * n / (2 * n - k))
    try:
        J = _pinhole_jacobian(L, obj) if pinhole else dlt_jacobian(L, obj)       # (M, 2, k)
    except CalibrationError:
        return np.full(len(obj), np.inf)
    scale = np.linalg.norm(J[known].reshape(-1, k), axis=0)
    scale[scale == 0] = 1.0
    Jn = J / scale
    A = Jn[known].reshape(-1, k)
    C = np.linalg.pinv(A.T @ A)
    lever = np.einsum("mai,ij,maj->m", Jn, C, Jn)             # trace of J_m C J_m^T
    return s * np.sqrt(1.0 + 0.5 * lever)
