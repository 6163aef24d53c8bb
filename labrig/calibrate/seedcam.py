"""The first camera of a marker search: a pinhole fit on a few clicked seeds, from several starts.

Why this module exists: labrig.geometry.fit.fit_pinhole_dlt starts its least-squares fit from
the linear 11-parameter DLT. On 6 seeds clicked 1-2 px off, that linear DLT can be far from any
real camera, and the fit then ends in a local minimum with the seeds themselves 16-300 px off
(tuning scene 1 resized to 6 px balls, camera 2: every other marker predicted 15-800 px wrong,
24% found). A pinhole camera is also fixed by a pose for a guessed focal length
(cv2.solvePnP, SQPnP: a global solver for any n >= 3), so the fit is started from the linear
DLT and from poses at focal lengths spread over the plausible range, and the start whose fit
reprojects the seeds best is kept.
"""
from __future__ import annotations

import cv2
import numpy as np
from scipy.optimize import least_squares

from labrig.errors import CalibrationError
from labrig.geometry.dlt import decompose_dlt, dlt_from_camera_matrix
from labrig.geometry.fit import MIN_MARKERS, fit_pinhole_dlt

FOCAL_STARTS = np.geomspace(0.25, 16.0, 7)
"""Focal lengths tried as starts, in image widths (a 2048 px sensor: 512-32768 px)."""
GOOD_RMS_PX = 3.0
"""A fit from the linear DLT that reprojects the seeds this well (RMS px) is kept as it is
(clicks are ~1.5 px off; the failed fits leave seeds 16-300 px off)."""
REFINED = 2
"""Of the starts, the ones with the lowest reprojection error are refined."""


def _camera(p: np.ndarray, cx: float, cy: float) -> np.ndarray:
    f = np.exp(p[0])
    K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])
    return K @ np.c_[cv2.Rodrigues(p[1:4])[0], p[4:7]]


def _residuals(p, X, x, cx, cy):
    h = np.c_[X, np.ones(len(X))] @ _camera(p, cx, cy).T
    z = np.where(np.abs(h[:, 2:3]) > 1e-9, h[:, 2:3], 1e-9)
    # a point behind the camera costs as much as being far off in the image
    return np.r_[(h[:, :2] / z - x).ravel(), 1e3 * np.minimum(h[:, 2], 0.0)]


def _starts(X, x, L0, W, cx, cy):
    out = []
    try:
        if L0 is None:
            raise CalibrationError("no linear start")
        K, R, t = decompose_dlt(L0)
        u_, _, vt = np.linalg.svd(R)
        out.append(np.r_[np.log(max(float(np.sqrt(abs(K[0, 0] * K[1, 1]))), 1.0)),
                         cv2.Rodrigues(u_ @ vt)[0].ravel(), t])
    except CalibrationError:
        pass
    for f in W * FOCAL_STARTS:
        K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])
        try:
            ok, rvec, tvec = cv2.solvePnP(X, x, K, None, flags=cv2.SOLVEPNP_SQPNP)
        except cv2.error:
            continue
        if ok:
            out.append(np.r_[np.log(f), rvec.ravel(), tvec.ravel()])
    return out


def pinhole_from_seeds(xyz: np.ndarray, uv: np.ndarray, image_size: tuple[int, int]) -> np.ndarray:
    """(11,) DLT of the pinhole camera (square pixels, no skew, principal point at the image
    centre) that best fits the known markers (NaN rows = unknown, >= 4 known; below
    MIN_MARKERS from the pose starts only), the best of several starts."""
    seen = np.all(np.isfinite(uv), axis=1)
    if seen.sum() < 4:
        raise CalibrationError(f"a pinhole fit needs 4 markers, got {int(seen.sum())}")
    L0 = fit_pinhole_dlt(xyz, uv, image_size) if seen.sum() >= MIN_MARKERS else None
    X = np.ascontiguousarray(np.asarray(xyz, float)[seen])
    x = np.ascontiguousarray(np.asarray(uv, float)[seen])
    W, H = image_size
    cx, cy = (W - 1) / 2.0, (H - 1) / 2.0
    best, best_cost = L0, np.inf
    if L0 is not None:
        e0 = _fit_error(L0, X, x)
        best_cost = float(np.sum(e0 ** 2))
        if float(np.sqrt(np.mean(e0 ** 2))) <= GOOD_RMS_PX:
            return L0
    starts = sorted(_starts(X, x, L0, W, cx, cy), key=lambda p: float(np.sum(_residuals(p, X, x, cx, cy) ** 2)))
    for p0 in starts[:REFINED]:
        res = least_squares(_residuals, p0, args=(X, x, cx, cy), method="lm", x_scale="jac")
        if not np.all(np.isfinite(res.x)):
            continue
        try:
            L = dlt_from_camera_matrix(_camera(res.x, cx, cy))
        except CalibrationError:
            continue
        cost = float(np.sum(_fit_error(L, X, x) ** 2))
        if cost < best_cost - 1e-9:
            best, best_cost = L, cost
    if best is None:
        raise CalibrationError("pinhole fit: no start converged")
    return best


def _fit_error(L: np.ndarray, X: np.ndarray, x: np.ndarray) -> np.ndarray:
    h = np.c_[X, np.ones(len(X))] @ np.r_[L, 1.0].reshape(3, 4).T
    if np.any(h[:, 2] <= 0) and np.any(h[:, 2] > 0):
        return np.full(len(x), 1e6)          # markers on both sides of the camera
    return np.linalg.norm(h[:, :2] / h[:, 2:3] - x, axis=1)
