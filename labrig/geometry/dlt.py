"""DLT maths (the paper's Eq. 1): pure numpy, no I/O.

Coefficients are 11 numbers L1..L11 per camera, stored as an array of shape
(11,) for one camera or (C, 11) for a rig. They map a world point (X, Y, Z)
to image coordinates in labrig's convention (0-based, upper-left origin):

    u = (L1 X + L2 Y + L3 Z + L4) / (L9 X + L10 Y + L11 Z + 1)
    v = (L5 X + L6 Y + L7 Z + L8) / (L9 X + L10 Y + L11 Z + 1)

Coefficients that carry a lens model (labrig.geometry.lens.LensDLT, from
RigCalibration.lens_coefs) go through it: :func:`project` distorts after the
DLT, :func:`reconstruct` undistorts the observed pixels before solving and
measures its reprojection errors in observed pixels. A plain array is the
plain DLT.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import rq

from labrig.errors import CalibrationError
from labrig.geometry.lens import distort_cameras, distortion_of, undistort_cameras


def dlt_from_camera_matrix(P: np.ndarray) -> np.ndarray:
    """(11,) DLT coefficients from a 3x4 projection matrix P (pixels ~ P @ [X,Y,Z,1]).

    Raises CalibrationError when P[2, 3] == 0 (the world origin lies on the
    camera's principal plane, which the 11-parameter DLT cannot express).
    """
    P = np.asarray(P, dtype=float)
    if P.shape != (3, 4):
        raise CalibrationError(f"camera matrix must be 3x4, got {P.shape}")
    if abs(P[2, 3]) < 1e-12 * np.abs(P).max():
        raise CalibrationError("camera matrix has P[2,3] = 0: DLT undefined for this origin")
    P = P / P[2, 3]
    return np.array([P[0, 0], P[0, 1], P[0, 2], P[0, 3],
                     P[1, 0], P[1, 1], P[1, 2], P[1, 3],
                     P[2, 0], P[2, 1], P[2, 2]])


def camera_matrix_from_dlt(L: np.ndarray) -> np.ndarray:
    """3x4 projection matrix from (11,) DLT coefficients (P[2,3] = 1)."""
    L = _check_coefs(L)
    if L.ndim != 1:
        raise CalibrationError("camera_matrix_from_dlt takes one camera's (11,) coefficients")
    return np.array([[L[0], L[1], L[2], L[3]],
                     [L[4], L[5], L[6], L[7]],
                     [L[8], L[9], L[10], 1.0]])


def _check_coefs(L: np.ndarray) -> np.ndarray:
    L = np.asarray(L, dtype=float)
    if L.shape[-1] != 11 or L.ndim not in (1, 2):
        raise CalibrationError(f"DLT coefficients must have shape (11,) or (C, 11), got {L.shape}")
    if not np.all(np.isfinite(L)):
        raise CalibrationError("DLT coefficients contain NaN or inf")
    return L


def project(L: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """Project world points into cameras.

    L: (11,) -> returns (..., 2) for xyz (..., 3).
    L: (C, 11) -> returns (..., C, 2).
    NaN in xyz gives NaN out. Through the lens model of a LensDLT.
    """
    lens = L
    L = _check_coefs(L)
    xyz = np.asarray(xyz, dtype=float)
    if xyz.shape[-1] != 3:
        raise CalibrationError(f"points must have a last axis of 3, got {xyz.shape}")
    single = L.ndim == 1
    Lc = L[None] if single else L                       # (C, 11)
    X, Y, Z = xyz[..., 0, None], xyz[..., 1, None], xyz[..., 2, None]   # (..., 1)
    den = Lc[:, 8] * X + Lc[:, 9] * Y + Lc[:, 10] * Z + 1.0
    u = (Lc[:, 0] * X + Lc[:, 1] * Y + Lc[:, 2] * Z + Lc[:, 3]) / den
    v = (Lc[:, 4] * X + Lc[:, 5] * Y + Lc[:, 6] * Z + Lc[:, 7]) / den
    out = np.stack([u, v], axis=-1)                     # (..., C, 2)
    out = out[..., 0, :] if single else out
    return out if distortion_of(lens) is None else distort_cameras(lens, out)


def reconstruct(L: np.ndarray, uv: np.ndarray, min_cameras: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least-squares 3D reconstruction from any cameras that see each point.

    L: (C, 11); uv: (..., C, 2) with NaN where a camera does not see the point.
    Returns (xyz (..., 3), residual (...,), reproj (..., C)):
      residual = sqrt(SSE / (2n - 3)) over the n cameras used (DLTdv's dltres),
      reproj   = per-camera reprojection error in pixels (NaN where unused).
    Points seen by fewer than ``min_cameras`` cameras give NaN.
    Vectorised: two rows per camera, normal equations solved in one batch.
    A LensDLT's observed pixels are undistorted first; reproj is in observed pixels.
    """
    lens = L
    L = _check_coefs(L)
    if L.ndim != 2:
        raise CalibrationError("reconstruct needs (C, 11) coefficients")
    uv = np.asarray(uv, dtype=float)
    C = L.shape[0]
    if uv.shape[-2:] != (C, 2):
        raise CalibrationError(f"uv must have shape (..., {C}, 2), got {uv.shape}")
    lead = uv.shape[:-2]
    observed = uv.reshape(-1, C, 2)
    flat = undistort_cameras(lens, observed)
    seen = np.all(np.isfinite(flat), axis=-1)          # (N, C)
    u = np.where(seen, flat[..., 0], 0.0)
    v = np.where(seen, flat[..., 1], 0.0)
    w = seen.astype(float)
    # Rows: A1 = [u L9 - L1, u L10 - L2, u L11 - L3], b1 = L4 - u ; same for v.
    A1 = u[..., None] * L[None, :, 8:11] - L[None, :, 0:3]     # (N, C, 3)
    b1 = L[None, :, 3] - u
    A2 = v[..., None] * L[None, :, 8:11] - L[None, :, 4:7]
    b2 = L[None, :, 7] - v
    A1 *= w[..., None]; A2 *= w[..., None]; b1 = b1 * w; b2 = b2 * w
    AtA = np.einsum("nci,ncj->nij", A1, A1) + np.einsum("nci,ncj->nij", A2, A2)
    Atb = np.einsum("nci,nc->ni", A1, b1) + np.einsum("nci,nc->ni", A2, b2)
    n = seen.sum(axis=1)
    ok = n >= max(2, min_cameras)
    xyz = np.full((flat.shape[0], 3), np.nan)
    if ok.any():
        det = np.linalg.det(AtA[ok])
        good = np.abs(det) > 1e-300
        idx = np.flatnonzero(ok)[good]
        xyz[idx] = np.linalg.solve(AtA[idx], Atb[idx][..., None])[..., 0]
    proj = project(lens, xyz)                            # (N, C, 2), observed pixels
    err = np.linalg.norm(proj - observed, axis=-1)
    reproj = np.where(seen & np.isfinite(xyz[:, :1]), err, np.nan)
    sse = np.nansum(reproj ** 2, axis=1)
    dof = 2 * n - 3
    with np.errstate(invalid="ignore", divide="ignore"):
        residual = np.where(ok & np.isfinite(xyz[:, 0]), np.sqrt(sse / np.maximum(dof, 1)), np.nan)
    return xyz.reshape(*lead, 3), residual.reshape(lead), reproj.reshape(*lead, C)


def decompose_dlt(L: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split one camera's (11,) DLT into intrinsics and pose: P ~ K [R | t].

    Returns (K (3,3) with K[2,2] = 1 and positive focal lengths, R (3,3) a
    rotation (det +1), t (3,)), so that a world point X maps to camera
    coordinates R X + t (z > 0 in front of the camera) and to pixels by K.
    K may carry a small skew K[0,1]: the 11-parameter DLT has one more degree
    of freedom than a pinhole camera with square-axis pixels.
    RQ decomposition of the left 3x3 block (scipy.linalg.rq).
    """
    P = camera_matrix_from_dlt(L)
    M = P[:, :3]
    if abs(np.linalg.det(M)) < 1e-12 * np.abs(M).max() ** 3:
        raise CalibrationError("DLT coefficients are degenerate (singular 3x3 block): cannot decompose")
    K, R = rq(M)
    S = np.diag(np.sign(np.diag(K)))          # make the focal lengths positive
    K, R = K @ S, S @ R
    t = np.linalg.solve(K, P[:, 3])
    # P is known up to a factor s: M = s K' R'. With K's diagonal forced positive,
    # det(R) = sign(s); flipping R and t when it is negative gives the pose that
    # puts the points in front of the camera (z = R X + t > 0).
    if np.linalg.det(R) < 0:
        R, t = -R, -t
    return K / K[2, 2], R, t


def camera_center(L: np.ndarray) -> np.ndarray:
    """(3,) world position of the camera's centre of projection."""
    P = camera_matrix_from_dlt(L)
    return -np.linalg.solve(P[:, :3], P[:, 3])
