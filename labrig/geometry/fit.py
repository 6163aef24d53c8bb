"""Fitting DLT coefficients to a calibration object: pure numpy/scipy, no I/O.

This is where the 11 DLT numbers of a camera come from: 3D marker positions
(mm) and the pixels where the camera saw them. The linear fit is the
normalised DLT (Hartley & Zisserman, "Multiple View Geometry", alg. 4.2):
points are centred and scaled before the homogeneous SVD solve, which keeps
the system well conditioned with mm-scale world and 2048-px image
coordinates. An optional Levenberg-Marquardt refinement then minimises the
reprojection error itself (scipy.optimize.least_squares).

Every check a user can fail (too few markers, coplanar or collinear markers,
NaN, duplicates, mismatched counts) raises CalibrationError naming the
problem.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from labrig.errors import CalibrationError
from labrig.geometry.dlt import decompose_dlt, dlt_from_camera_matrix, project

MIN_MARKERS = 6
_PLANAR_TOL = 1e-3     # smallest / largest spread of the 3D points (singular values)


def validate_object_points(xyz: np.ndarray, what: str = "object points") -> np.ndarray:
    """(M, 3) float array of marker positions; raises CalibrationError when unusable.

    Checks the shape, NaN/inf, duplicate markers, and that the markers are
    neither collinear nor coplanar (a 3D DLT needs >= 6 non-coplanar points).
    """
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise CalibrationError(f"{what} must be an (M, 3) array of x, y, z, got shape {xyz.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(xyz), axis=1))
    if bad.size:
        raise CalibrationError(f"{what}: marker(s) {_ids(bad)} contain NaN or inf")
    if xyz.shape[0] < MIN_MARKERS:
        raise CalibrationError(
            f"{what}: {xyz.shape[0]} markers; a 3D DLT needs at least {MIN_MARKERS}")
    dup = _duplicates(xyz, atol=1e-9 * max(1.0, float(np.abs(xyz).max())))
    if dup:
        raise CalibrationError(f"{what}: markers {dup[0] + 1} and {dup[1] + 1} have the same position")
    s = np.linalg.svd(xyz - xyz.mean(axis=0), compute_uv=False)
    if s[1] <= _PLANAR_TOL * s[0]:
        raise CalibrationError(f"{what}: the markers are collinear; a 3D DLT needs non-coplanar markers")
    if s[2] <= _PLANAR_TOL * s[0]:
        raise CalibrationError(f"{what}: the markers are coplanar; a 3D DLT needs non-coplanar markers")
    return xyz


def _ids(idx) -> str:
    return ", ".join(str(int(i) + 1) for i in idx)


def _duplicates(pts: np.ndarray, atol: float):
    """First pair (i, j) of rows closer than atol, or None."""
    d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=-1)
    d[np.tril_indices(len(pts))] = np.inf
    i, j = np.unravel_index(np.argmin(d), d.shape)
    return (int(i), int(j)) if d[i, j] <= atol else None


def _pairs(xyz, uv, what: str):
    """Validated (object, image) pairs of the markers a camera sees (finite uv)."""
    xyz = np.asarray(xyz, dtype=float)
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise CalibrationError(f"{what}: image points must be (M, 2), got shape {uv.shape}")
    if xyz.ndim != 2 or xyz.shape[0] != uv.shape[0]:
        raise CalibrationError(
            f"{what}: {uv.shape[0]} image points for {xyz.shape[0] if xyz.ndim == 2 else '?'} "
            "object markers (counts must match; use NaN for markers not seen)")
    half = np.isfinite(uv[:, 0]) != np.isfinite(uv[:, 1])
    if half.any():
        raise CalibrationError(f"{what}: marker(s) {_ids(np.flatnonzero(half))} have only one of x, y")
    seen = np.all(np.isfinite(uv), axis=1)
    if seen.sum() < MIN_MARKERS:
        raise CalibrationError(
            f"{what}: only {int(seen.sum())} markers seen; a DLT needs at least {MIN_MARKERS}")
    dup = _duplicates(uv[seen], atol=1e-6)
    if dup:
        ids = np.flatnonzero(seen)
        raise CalibrationError(
            f"{what}: markers {ids[dup[0]] + 1} and {ids[dup[1]] + 1} are at the same image point")
    validate_object_points(xyz[seen], what=f"{what}: seen markers")
    return xyz[seen], uv[seen], seen


def _normaliser(pts: np.ndarray) -> np.ndarray:
    """Similarity T with T @ [p, 1] centred and of mean distance sqrt(dim)."""
    dim = pts.shape[1]
    c = pts.mean(axis=0)
    d = np.linalg.norm(pts - c, axis=1).mean()
    s = np.sqrt(dim) / d
    T = np.eye(dim + 1)
    T[:dim, :dim] *= s
    T[:dim, dim] = -s * c
    return T


def fit_dlt_linear(xyz: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(11,) DLT from >= 6 non-coplanar correspondences; NaN rows of uv are skipped."""
    X, x, _ = _pairs(xyz, uv, "DLT fit")
    T3, T2 = _normaliser(X), _normaliser(x)
    Xn = (T3 @ np.c_[X, np.ones(len(X))].T).T
    xn = (T2 @ np.c_[x, np.ones(len(x))].T).T
    n = len(X)
    A = np.zeros((2 * n, 12))
    A[0::2, 0:4] = Xn
    A[0::2, 8:12] = -xn[:, :1] * Xn
    A[1::2, 4:8] = Xn
    A[1::2, 8:12] = -xn[:, 1:2] * Xn
    _, s, vt = np.linalg.svd(A)
    Pn = vt[-1].reshape(3, 4)
    P = np.linalg.solve(T2, Pn @ T3)
    return dlt_from_camera_matrix(P)


def refine_dlt(L0: np.ndarray, xyz: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Refine (11,) coefficients by minimising the reprojection error in pixels (LM)."""
    X, x, _ = _pairs(xyz, uv, "DLT refinement")
    L0 = np.asarray(L0, dtype=float)
    scale = np.where(np.abs(L0) > 0, np.abs(L0), 1.0)   # work in units of the start values

    def fun(p):
        return (project(p * scale, X) - x).ravel()

    res = least_squares(fun, L0 / scale, method="lm", x_scale="jac")
    if not res.success or not np.all(np.isfinite(res.x)):
        raise CalibrationError(f"DLT refinement did not converge: {res.message}")
    return res.x * scale


def fit_dlt(xyz: np.ndarray, uv: np.ndarray, refine: bool = True) -> np.ndarray:
    """(11,) DLT coefficients: normalised linear fit, then (optionally) LM refinement.

    xyz: (M, 3) mm; uv: (M, 2) pixels (labrig convention), NaN for markers not seen.
    """
    L = fit_dlt_linear(xyz, uv)
    return refine_dlt(L, xyz, uv) if refine else L


def marker_errors(L: np.ndarray, xyz: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """(M, 2) reprojected minus observed pixels; NaN for markers not seen."""
    return project(L, np.asarray(xyz, dtype=float)) - np.asarray(uv, dtype=float)


def rms_residual(err: np.ndarray, n_params: int = 0) -> float:
    """RMS over all u and v components of (M, 2) errors (NaN rows ignored).

    n_params=0 gives the plain RMS (DLTcal's per-camera residual);
    n_params=11 gives the unbiased noise estimate sqrt(SSE / (2M - 11)).
    """
    e = err[np.all(np.isfinite(err), axis=1)]
    dof = e.size - n_params
    if dof <= 0:
        return float("nan")
    return float(np.sqrt(np.sum(e ** 2) / dof))


def dlt_jacobian(L: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    """(M, 2, 11) derivative of the projected (u, v) of each point with respect to L1..L11."""
    X = np.asarray(xyz, dtype=float)
    uv = project(L, X)
    d = X @ L[8:11] + 1.0
    h = np.c_[X, np.ones(len(X))] / d[:, None]              # (M, 4)
    J = np.zeros((len(X), 2, 11))
    J[:, 0, 0:4] = h
    J[:, 1, 4:8] = h
    J[:, 0, 8:11] = -uv[:, :1] * X / d[:, None]
    J[:, 1, 8:11] = -uv[:, 1:] * X / d[:, None]
    return J


def leave_one_out(xyz: np.ndarray, uv: np.ndarray, refine: bool = False,
                  alpha: float = 0.01, min_px: float = 1.0) -> dict:
    """Leave-one-out analysis of one camera's markers.

    For each seen marker m: fit without m, then record the error e_m of m's
    prediction (px), the RMS of the others and its drop against the full fit
    (DLTcal8's statistic). The flag is a proper outlier test: e_m is compared
    with the spread the fit of the others predicts for it,
    t^2 = e^T [s^2 (I + J_m (J^T J)^-1 J_m^T)]^-1 e, with s the noise
    estimate of the fit without m (so an outlier cannot hide by inflating
    it) and J the DLT Jacobian; t^2 / 2 follows F(2, 2(n-1) - 11). A marker is
    flagged when its p-value is below alpha / n (Bonferroni over the n
    markers) and its prediction error exceeds ``min_px`` pixels (which keeps
    numerically perfect data from flagging 1e-9 px differences).

    Returns dict(pred_error (M,), rms_without (M,), rms_drop (M,), t2 (M,),
    flagged (M,) bool, rms float). Markers that cannot be left out (not
    seen, or too few or degenerate left) give NaN / False.
    """
    from scipy.stats import f as f_dist

    xyz = np.asarray(xyz, dtype=float)
    uv = np.asarray(uv, dtype=float)
    _, _, seen = _pairs(xyz, uv, "leave-one-out")
    M, n = len(uv), int(seen.sum())
    full = rms_residual(marker_errors(fit_dlt(xyz, uv, refine), xyz, uv))
    pred, rms_wo, t2 = np.full(M, np.nan), np.full(M, np.nan), np.full(M, np.nan)
    dof = 2 * (n - 1) - 11
    if dof > 0:
        for m in np.flatnonzero(seen):
            uv_m = uv.copy()
            uv_m[m] = np.nan
            try:
                L = fit_dlt(xyz, uv_m, refine)
            except CalibrationError:
                continue          # leaving m out makes the rest degenerate (e.g. coplanar)
            err = marker_errors(L, xyz, uv)
            e = err[m].copy()
            pred[m] = float(np.linalg.norm(e))
            err[m] = np.nan
            rms_wo[m] = rms_residual(err)
            s2 = rms_residual(err, 11) ** 2
            J = dlt_jacobian(L, xyz)
            others = seen.copy()
            others[m] = False
            Jo = J[others].reshape(-1, 11)
            cov = np.eye(2) + J[m] @ np.linalg.solve(Jo.T @ Jo, J[m].T)
            t2[m] = float(e @ np.linalg.solve(cov, e)) / max(s2, 1e-300)
    flagged = np.zeros(M, dtype=bool)
    if dof > 0:
        crit = 2.0 * f_dist.ppf(1.0 - alpha / n, 2, dof)
        ok = np.isfinite(t2)
        flagged[ok] = (t2[ok] > crit) & (pred[ok] > min_px)
    return {"pred_error": pred, "rms_without": rms_wo, "rms_drop": full - rms_wo,
            "t2": t2, "flagged": flagged, "rms": full}


def fit_pinhole_dlt(xyz: np.ndarray, uv: np.ndarray, image_size: tuple[int, int]) -> np.ndarray:
    """(11,) DLT of the best pinhole camera with square pixels, no skew and the
    principal point at the image centre (7 parameters: f, rotation, translation).

    Far better conditioned than the 11-parameter DLT when only ~6 markers are
    known, so it predicts the remaining markers reliably when seeding the
    marker correspondence; not a final calibration. Starts from the linear DLT.
    """
    import cv2



    X, x, _ = _pairs(xyz, uv, "pinhole fit")
    W, H = image_size
    cx, cy = (W - 1) / 2.0, (H - 1) / 2.0
    try:
        K, R, t = decompose_dlt(fit_dlt_linear(xyz, uv))
        f0 = float(np.sqrt(abs(K[0, 0] * K[1, 1])))
        u_, _, vt = np.linalg.svd(R)
        rvec0 = cv2.Rodrigues(u_ @ vt)[0].ravel()
    except CalibrationError:
        f0, rvec0, t = float(W), np.zeros(3), np.array([0.0, 0.0, 1000.0])

    def camera(p):
        K = np.array([[np.exp(p[0]), 0, cx], [0, np.exp(p[0]), cy], [0, 0, 1.0]])
        R = cv2.Rodrigues(p[1:4])[0]
        return K @ np.c_[R, p[4:7]]

    def fun(p):
        P = camera(p)
        h = np.c_[X, np.ones(len(X))] @ P.T
        return (h[:, :2] / h[:, 2:3] - x).ravel()

    p0 = np.r_[np.log(max(f0, 1.0)), rvec0, t]
    res = least_squares(fun, p0, method="lm", x_scale="jac")
    if not np.all(np.isfinite(res.x)):
        raise CalibrationError(f"pinhole fit did not converge: {res.message}")
    return dlt_from_camera_matrix(camera(res.x))
