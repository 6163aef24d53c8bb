"""Fitting the lens-distortion model (labrig.geometry.distortion) and choosing it by leave-one-out.

:func:`fit_distorted` fits the 15 numbers (11 DLT + k1, k2, p1, p2) by
Levenberg-Marquardt from the plain DLT; :func:`choose_model` keeps the
distortion only when it lowers the leave-one-out prediction error (it has 4
more parameters to overfit with).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from labrig.geometry.fit import _pairs, fit_dlt
from labrig.errors import CalibrationError
from labrig.geometry.distortion import distort, identity, project_distorted
from labrig.geometry.dlt import project

__all__ = ["LOO_GAIN", "choose_model", "fit_distorted", "loo_rms", "project_distorted"]

LOO_GAIN = 0.95
"""The distortion model is chosen when its leave-one-out RMS is below 0.95x the plain DLT's."""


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
