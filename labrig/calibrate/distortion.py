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

:func:`fit_distorted` fits the 15 numbers by Levenberg-Marquardt from the
plain DLT; :func:`choose_model` keeps the distortion only when it lowers the
leave-one-out prediction error (it has 4 more parameters to overfit with).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from labrig.calibrate.dlt import decompose_dlt, project
from labrig.calibrate.fit import _pairs, fit_dlt
from labrig.errors import CalibrationError

N_DIST = 7
LOO_GAIN = 0.95
"""The distortion model is chosen when its leave-one-out RMS is below 0.95x the plain DLT's."""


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


def fit_distorted(xyz: np.ndarray, uv: np.ndarray, L0: np.ndarray | None = None):
    """(L (11,), d (7,)) minimising the reprojection error with distortion (LM)."""
    X, x, _ = _pairs(xyz, uv, "distortion fit")
    if len(X) < 10:
        raise CalibrationError(f"distortion fit: {len(X)} markers; the 15-parameter model needs >= 10")
    L0 = fit_dlt(xyz, uv) if L0 is None else np.asarray(L0, float)
    d0 = identity(L0)
    scale = np.where(np.abs(L0) > 0, np.abs(L0), 1.0)

    def fun(p):
        d = np.r_[d0[:3], p[11:]]
        return (distort(project(p[:11] * scale, X), d) - x).ravel()

    res = least_squares(fun, np.r_[L0 / scale, 0.0, 0.0, 0.0, 0.0], method="lm", x_scale="jac")
    if not np.all(np.isfinite(res.x)):
        raise CalibrationError(f"distortion fit did not converge: {res.message}")
    return res.x[:11] * scale, np.r_[d0[:3], res.x[11:]]


def loo_rms(xyz: np.ndarray, uv: np.ndarray, distorted: bool) -> float:
    """RMS over markers of the prediction error of each marker from a fit without it."""
    uv = np.asarray(uv, float)
    seen = np.flatnonzero(np.all(np.isfinite(uv), axis=1))
    errs = []
    for m in seen:
        u = uv.copy()
        u[m] = np.nan
        try:
            if distorted:
                L, d = fit_distorted(xyz, u)
                p = project_distorted(L, d, xyz[m])
            else:
                p = project(fit_dlt(xyz, u), xyz[m])
        except CalibrationError:
            continue
        errs.append(float(np.sum((p - uv[m]) ** 2)))
    return float(np.sqrt(np.mean(errs))) if errs else float("nan")


def choose_model(xyz: np.ndarray, uv: np.ndarray, allow: bool = True):
    """(L, d or None, {"loo_plain": px, "loo_distorted": px or NaN}) for one camera:
    the distortion model when it lowers the leave-one-out error by LOO_GAIN, else the plain DLT."""
    L = fit_dlt(xyz, uv)
    info = {"loo_plain": float("nan"), "loo_distorted": float("nan")}
    n = int(np.all(np.isfinite(np.asarray(uv, float)), axis=1).sum())
    if not allow or n < 12:
        return L, None, info
    info["loo_plain"] = loo_rms(xyz, uv, False)
    info["loo_distorted"] = loo_rms(xyz, uv, True)
    if info["loo_distorted"] < LOO_GAIN * info["loo_plain"]:
        Ld, d = fit_distorted(xyz, uv, L)
        return Ld, d, info
    return L, None, info
