"""Fitting the lens-distortion model (labrig.geometry.distortion) and choosing it by leave-one-out.

:func:`fit_distorted` fits the 11 DLT numbers and some of k1, k2, p1, p2 by
Levenberg-Marquardt from the plain DLT. :func:`choose_model` tries nested
models, k1, then k1 k2, then k1 k2 p1 p2, and keeps a richer one only when it
lowers the leave-one-out prediction error of the one before by LOO_GAIN
(the plain DLT first; the first that does not stops the search): each term is another way to overfit, and on a small
object k2 is nearly the same as k1 where the markers are, so fitting both
freely gave k2 values 30x too large that bent the paw volume outside the
markers (issue 15: the model was worse than the plain DLT there).
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

from labrig.geometry.fit import _pairs, fit_dlt
from labrig.errors import CalibrationError
from labrig.geometry.distortion import distort, identity, project_distorted
from labrig.geometry.dlt import project

__all__ = ["LOO_GAIN", "MODELS", "choose_model", "fit_distorted", "loo_rms", "project_distorted"]

LOO_GAIN = 0.95
"""A richer model is chosen when its leave-one-out RMS is below 0.95x the simpler one's."""
MODELS: dict[str, tuple[int, ...]] = {"k1": (0,), "k1 k2": (0, 1), "k1 k2 p1 p2": (0, 1, 2, 3)}
"""The nested lens models tried, by name: indices into (k1, k2, p1, p2) that are fitted."""
ALL_TERMS = MODELS["k1 k2 p1 p2"]


def fit_distorted(xyz: np.ndarray, uv: np.ndarray, L0: np.ndarray | None = None,
                  terms: tuple[int, ...] = ALL_TERMS, d0: np.ndarray | None = None):
    """(L (11,), d (7,)) minimising the reprojection error with the distortion terms
    ``terms`` (indices into k1, k2, p1, p2; the others stay 0) free (LM, analytic Jacobian).

    The start is the plain DLT ``L0`` (fitted here when None) with no bending, or, with ``d0``
    (a (7,) row), ``d0``'s centre, scale and terms: a leave-one-out refit starts from the fit on
    all markers and takes a few iterations instead of a full descent."""
    X, x, _ = _pairs(xyz, uv, "distortion fit")
    if len(X) < 10:
        raise CalibrationError(f"distortion fit: {len(X)} markers; the 15-parameter model needs >= 10")
    L0 = fit_dlt(xyz, uv) if L0 is None else np.asarray(L0, float)
    d0 = identity(L0) if d0 is None else np.asarray(d0, float)
    scale = np.where(np.abs(L0) > 0, np.abs(L0), 1.0)
    free = list(terms)

    def dist(p):
        k = np.zeros(4)
        k[free] = p[11:]
        return np.r_[d0[:3], k]

    def fun(p):
        return (distort(project(p[:11] * scale, X), dist(p)) - x).ravel()

    def jac(p):
        return _jacobian(p[:11] * scale, dist(p), X, free) * np.r_[scale, np.ones(len(free))]

    res = least_squares(fun, np.r_[L0 / scale, d0[3:][free]], jac=jac, method="lm", x_scale="jac")
    if not np.all(np.isfinite(res.x)):
        raise CalibrationError(f"distortion fit did not converge: {res.message}")
    return res.x[:11] * scale, dist(res.x)


def _jacobian(L: np.ndarray, d: np.ndarray, X: np.ndarray, free: list[int]) -> np.ndarray:
    """d(distorted pixels, raveled u0 v0 u1 v1 ...) / d(L1..L11, the free k1 k2 p1 p2): (2N, 11 + len(free))."""
    n = len(X)
    Xh = np.c_[X, np.ones(n)]
    w = Xh @ np.r_[L[8:11], 1.0]
    u = (Xh @ L[0:4]) / w
    v = (Xh @ L[4:8]) / w
    dp = np.zeros((n, 2, 11))                      # d(u, v) / dL of the plain DLT
    dp[:, 0, 0:4] = Xh / w[:, None]
    dp[:, 1, 4:8] = Xh / w[:, None]
    dp[:, 0, 8:11] = -u[:, None] * X / w[:, None]
    dp[:, 1, 8:11] = -v[:, None] * X / w[:, None]
    cx, cy, f, k1, k2, p1, p2 = d
    xn, yn = (u - cx) / f, (v - cy) / f
    r2 = xn * xn + yn * yn
    rad = 1 + k1 * r2 + k2 * r2 * r2
    g = 2 * (k1 + 2 * k2 * r2)                     # d rad / d r2, times 2
    dd = np.empty((n, 2, 2))                       # d(distorted) / d(u, v): the normalisation cancels
    dd[:, 0, 0] = rad + g * xn * xn + 2 * p1 * yn + 6 * p2 * xn
    dd[:, 0, 1] = g * xn * yn + 2 * p1 * xn + 2 * p2 * yn
    dd[:, 1, 0] = g * xn * yn + 2 * p1 * xn + 2 * p2 * yn
    dd[:, 1, 1] = rad + g * yn * yn + 6 * p1 * yn + 2 * p2 * xn
    dk = f * np.stack([np.stack([xn * r2, yn * r2], -1), np.stack([xn * r2 * r2, yn * r2 * r2], -1),
                       np.stack([2 * xn * yn, r2 + 2 * yn * yn], -1), np.stack([r2 + 2 * xn * xn, 2 * xn * yn], -1)],
                      -1)                          # (n, 2, 4): d(distorted) / d(k1, k2, p1, p2)
    J = np.concatenate([np.einsum("nij,njk->nik", dd, dp), dk[:, :, free]], axis=2)
    return J.reshape(2 * n, -1)


def loo_rms(xyz: np.ndarray, uv: np.ndarray, distorted: bool, terms: tuple[int, ...] = ALL_TERMS) -> float:
    """RMS over markers of the prediction error of each marker from a fit without it (a lens
    model's refits start from its fit on all markers)."""
    uv = np.asarray(uv, float)
    seen = np.flatnonzero(np.all(np.isfinite(uv), axis=1))
    start = None
    if distorted:
        try:
            start = fit_distorted(xyz, uv, terms=terms)
        except CalibrationError:
            return float("nan")
    errs = []
    for m in seen:
        u = uv.copy()
        u[m] = np.nan
        try:
            if start is not None:
                L, d = fit_distorted(xyz, u, start[0], terms, start[1])
                p = project_distorted(L, d, xyz[m])
            else:
                p = project(fit_dlt(xyz, u), xyz[m])
        except CalibrationError:
            continue
        errs.append(float(np.sum((p - uv[m]) ** 2)))
    return float(np.sqrt(np.mean(errs))) if errs else float("nan")


def choose_model(xyz: np.ndarray, uv: np.ndarray, allow: bool = True):
    """(L, d or None, info) for one camera: the plain DLT unless a lens model of MODELS lowers the
    leave-one-out error by LOO_GAIN (each richer one against the one chosen before it).
    info: {"loo_plain": px, "loo_distorted": px of the chosen lens model (or the best tried),
    "model": "plain" or the MODELS name, "loo_models": {name: px}}."""
    L = fit_dlt(xyz, uv)
    info: dict = {"loo_plain": float("nan"), "loo_distorted": float("nan"), "model": "plain", "loo_models": {}}
    n = int(np.all(np.isfinite(np.asarray(uv, float)), axis=1).sum())
    if not allow or n < 12:
        return L, None, info
    best = info["loo_plain"] = loo_rms(xyz, uv, False)
    chosen = None
    for name, terms in MODELS.items():
        e = info["loo_models"][name] = loo_rms(xyz, uv, True, terms)
        if not e < LOO_GAIN * best:
            break                                   # forward selection: no gain, no richer model
        best, chosen = e, name
    tried = [v for v in info["loo_models"].values() if np.isfinite(v)]
    info["loo_distorted"] = info["loo_models"][chosen] if chosen else (min(tried) if tried else float("nan"))
    if chosen is None:
        return L, None, info
    info["model"] = chosen
    Ld, d = fit_distorted(xyz, uv, L, MODELS[chosen])
    return Ld, d, info
