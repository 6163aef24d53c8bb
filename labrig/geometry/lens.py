"""Brown's lens distortion as pure maths, and DLT coefficients that carry it (:class:`LensDLT`).

Why this module exists: a calibration with a lens model must be used through
that model everywhere a 3D point meets a pixel (the tracker, the overlay,
exports). The tracker and other callers hold "the coefficients" as a (C, 11)
array and index it per camera (``coefs[cam]``, ``coefs[[a, b]]``) before
calling :func:`labrig.geometry.dlt.project` / ``reconstruct``. A
:class:`LensDLT` is that array with each camera's distortion row attached; the
row follows the camera through indexing, and ``dlt.project`` distorts after
the DLT, ``dlt.reconstruct`` undistorts the observed pixels before solving
(and reports reprojection errors in observed pixels). A plain ndarray is the
plain DLT, so plain files and callers keep working unchanged.

The model (OpenCV's k1, k2, p1, p2) in the DLT's normalised coordinates:

    x = (u - cx) / f, y = (v - cy) / f, r^2 = x^2 + y^2       (u, v: the DLT's pixel)
    x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2)
    y_d = y (1 + k1 r^2 + k2 r^4) + p1 (r^2 + 2 y^2) + 2 p2 x y
    u_d = cx + f x_d,  v_d = cy + f y_d

A camera's distortion is a (7,) row [cx, cy, f, k1, k2, p1, p2]; all-zero k and
p are the plain DLT.
"""
from __future__ import annotations

from typing import Any

import numpy as np

N_DIST = 7


def is_plain(d: Any) -> bool:
    return d is None or not np.any(np.asarray(d, float)[..., 3:])


def distort(uv: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Pixels (..., 2) of the ideal DLT -> the distorted pixels the camera sees.

    A plain row (all-zero k and p) is the identity whatever its centre and scale:
    a calibration where only some cameras have a lens model stores zeros (f = 0)
    for the others."""
    uv = np.asarray(uv, float)
    if is_plain(d):
        return uv
    cx, cy, f, k1, k2, p1, p2 = np.asarray(d, float)
    x = (uv[..., 0] - cx) / f
    y = (uv[..., 1] - cy) / f
    r2 = x * x + y * y
    rad = 1 + k1 * r2 + k2 * r2 * r2
    xd = x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([cx + f * xd, cy + f * yd], axis=-1)


def undistort(uv: np.ndarray, d: np.ndarray, iterations: int = 20) -> np.ndarray:
    """Inverse of :func:`distort` (fixed-point iteration; mild distortion). NaN stays NaN; a plain row is the identity."""
    uv = np.asarray(uv, float)
    if is_plain(d):
        return uv
    cx, cy, f, k1, k2, p1, p2 = np.asarray(d, float)
    xd = (uv[..., 0] - cx) / f
    yd = (uv[..., 1] - cy) / f
    x, y = xd.copy(), yd.copy()
    for _ in range(iterations):
        r2 = x * x + y * y
        rad = 1 + k1 * r2 + k2 * r2 * r2
        x = (xd - 2 * p1 * x * y - p2 * (r2 + 2 * x * x)) / rad
        y = (yd - p1 * (r2 + 2 * y * y) - 2 * p2 * x * y) / rad
    return np.stack([cx + f * x, cy + f * y], axis=-1)


class LensDLT(np.ndarray):
    """(C, 11) or (11,) DLT coefficients with each camera's distortion row in ``.distortion``
    ((C, 7) / (7,), or None for the plain DLT). Indexing cameras keeps their rows;
    anything else (a coefficient slice, arithmetic) gives a plain ndarray."""

    distortion: np.ndarray | None

    def __new__(cls, coefs: Any, distortion: Any = None) -> LensDLT:
        obj = np.array(coefs, dtype=float).view(cls)
        d = None if distortion is None else np.array(distortion, dtype=float)
        if d is not None and d.shape != obj.shape[:-1] + (N_DIST,):
            raise ValueError(f"distortion {d.shape} does not match coefficients {obj.shape}")
        obj.distortion = None if is_plain(d) else d
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        self.distortion = None

    def __array_wrap__(self, arr: Any, context: Any = None, return_scalar: bool = False) -> Any:  # arithmetic: plain
        out = np.asarray(arr).view(np.ndarray)
        return out[()] if return_scalar else out

    def __getitem__(self, key: Any) -> Any:
        out = np.ndarray.__getitem__(self.view(np.ndarray), key)
        cam_key = key[0] if isinstance(key, tuple) and all(isinstance(k, slice) and k == slice(None)
                                                           for k in key[1:]) else key
        if self.ndim != 2 or (isinstance(key, tuple) and cam_key is key) or np.ndim(out) == 0 \
                or np.shape(out)[-1] != 11:
            return out                                   # not a selection of cameras
        return LensDLT(out, None if self.distortion is None else self.distortion[cam_key])

    def __reduce__(self) -> Any:
        return LensDLT, (np.asarray(self.view(np.ndarray)), self.distortion)


def distortion_of(L: Any) -> np.ndarray | None:
    """The distortion rows carried by coefficients *L* (None for a plain array)."""
    return getattr(L, "distortion", None)


def undistort_cameras(L: Any, uv: np.ndarray) -> np.ndarray:
    """Observed pixels (..., C, 2) (or (..., 2) for one camera's (11,) L) -> the ideal DLT pixels."""
    d = distortion_of(L)
    uv = np.asarray(uv, float)
    if d is None:
        return uv
    if d.ndim == 1:
        return undistort(uv, d)
    return np.stack([undistort(uv[..., c, :], d[c]) for c in range(d.shape[0])], axis=-2)


def distort_cameras(L: Any, uv: np.ndarray) -> np.ndarray:
    """Ideal DLT pixels (..., C, 2) (or (..., 2) for one camera) -> the pixels the cameras see."""
    d = distortion_of(L)
    if d is None:
        return uv
    if d.ndim == 1:
        return distort(uv, d)
    return np.stack([distort(uv[..., c, :], d[c]) for c in range(d.shape[0])], axis=-2)


def lens_coefs_of(calibration: Any) -> LensDLT:
    """A calibration's (C, 11) coefficients with its lens model (``.distortion``, None = plain)
    attached: where the tracker obtains its projection and reconstruction."""
    return LensDLT(calibration.coefs, getattr(calibration, "distortion", None))
