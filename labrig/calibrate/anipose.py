"""Export a rig calibration as an anipose / aniposelib ``calibration.toml``.

anipose describes each camera as a pinhole (OpenCV conventions: 0-based
pixels, upper-left origin, x_cam = R X + t, Rodrigues rotation vector),
so each DLT is decomposed into K, R, t (labrig.geometry.dlt.decompose_dlt).
Two things do not carry over and are reported by :func:`anipose_export_error`:
the DLT's skew term (OpenCV's camera matrix has no skew, so it is dropped)
and nothing else - distortion is written as zeros because a DLT has none.
World units stay millimetres (anipose does not care about units).
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from labrig.geometry.dlt import decompose_dlt, project
from labrig.geometry.calibration import RigCalibration


def _pinhole(L):
    K, R, t = decompose_dlt(L)
    K0 = K.copy()
    K0[0, 1] = 0.0
    rvec, _ = cv2.Rodrigues(R)
    return K0, R, rvec.ravel(), t, K


def _fmt(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[ " + ", ".join(_fmt(x) for x in v) + ",]"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return repr(float(v))


def anipose_toml(cal: RigCalibration) -> str:
    """The text of an aniposelib CameraGroup calibration.toml for ``cal``."""
    lines = []
    for i, (name, L) in enumerate(zip(cal.camera_names, cal.coefs)):
        K0, _, rvec, t, _ = _pinhole(L)
        lines += [f"[cam_{i}]",
                  f"name = {_fmt(name)}",
                  f"size = {_fmt([int(cal.image_size[0]), int(cal.image_size[1])])}",
                  f"matrix = {_fmt([list(r) for r in K0])}",
                  f"distortions = {_fmt([0.0] * 5)}",
                  f"rotation = {_fmt(list(rvec))}",
                  f"translation = {_fmt(list(t))}",
                  ""]
    err = anipose_export_error(cal)
    lines += ["[metadata]", "adjusted = false",
              f"error = {_fmt(float(np.nanmax(err)) if err.size else 0.0)}",
              f'source = {_fmt("labrig DLT calibration " + cal.created)}', ""]
    return "\n".join(lines)


def write_anipose_toml(path, cal: RigCalibration) -> Path:
    path = Path(path)
    path.write_text(anipose_toml(cal))
    return path


def anipose_export_error(cal: RigCalibration, points: np.ndarray | None = None) -> np.ndarray:
    """(C,) max pixel difference between the DLT and its exported pinhole camera.

    Evaluated at ``points`` (N, 3) mm, default the calibration's object points
    (or a 100 mm cube around the world origin when it has none).
    """
    if points is None:
        points = cal.object_points
    if points is None:
        g = np.linspace(-50.0, 50.0, 3)
        points = np.stack(np.meshgrid(g, g, g), axis=-1).reshape(-1, 3)
    points = np.asarray(points, dtype=float)
    out = np.zeros(cal.n_cameras)
    for c, L in enumerate(cal.coefs):
        K0, _, rvec, t, _ = _pinhole(L)
        uv, _ = cv2.projectPoints(points.reshape(-1, 1, 3), rvec, t, K0, np.zeros(5))
        out[c] = float(np.max(np.linalg.norm(uv.reshape(-1, 2) - project(L, points), axis=1)))
    return out
