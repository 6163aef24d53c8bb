"""The marker finder's camera of many found markers: the DLT with the lens's k1 when it fits better.

Why this module exists: the finder judges a marker by where the camera of the other markers
puts it. Through a lens with radial distortion the plain DLT cannot put the markers near the
image edges where they are: with the simulator's k1 (-0.04 / +0.03) its residuals reach 1.2 px
on 50 px balls with every marker's true centre. That is more than the finder's tolerances for a
well-fitting camera (a seed is checked within 0.75 px of where the others put it), so the
markers at the edges were the ones dropped (tuning scenes 1-3 with distortion: 4 of 5 misses
at the outermost markers, seeds included). Here the camera of the others is the DLT plus k1
(labrig.calibrate.distortion.fit_distorted) once there are LENS_FROM markers, kept only when it
lowers their RMS residual by LENS_GAIN (without distortion it does not: the plain DLT stays).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from labrig.calibrate.distortion import fit_distorted, project_distorted
from labrig.errors import CalibrationError
from labrig.geometry.dlt import project
from labrig.geometry.fit import fit_dlt

LENS_FROM = 15
"""Markers known before k1 is fitted along with the DLT (12 parameters)."""
LENS_GAIN = 0.8
"""k1 is kept when the markers' RMS residual falls below 0.8x the plain DLT's."""
K1 = (0,)


def _rms(pred: np.ndarray, uv: np.ndarray) -> float:
    d = np.sum((pred - uv) ** 2, axis=1)
    return float(np.sqrt(np.nanmean(d)))


def _lens_camera(obj: np.ndarray, uv: np.ndarray, L: np.ndarray):
    """(xyz -> px with the DLT + k1, its RMS residual on uv) when LENS_FROM markers are known and
    k1 fits them better than the plain DLT L (by LENS_GAIN), else None."""
    if int(np.all(np.isfinite(uv), axis=1).sum()) < LENS_FROM:
        return None
    try:
        Ld, d = fit_distorted(obj, uv, L, K1)
    except CalibrationError:
        return None
    rms_lens = _rms(project_distorted(Ld, d, obj), uv)
    if not rms_lens < LENS_GAIN * _rms(project(L, obj), uv):
        return None
    return (lambda xyz: project_distorted(Ld, d, xyz)), rms_lens


def projector(obj: np.ndarray, uv: np.ndarray, L: np.ndarray | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """xyz (..., 3) -> px (..., 2): the camera of the known markers uv (NaN rows unknown): the DLT L
    (fitted when None), with k1 when LENS_FROM markers are known and k1 fits them better."""
    obj = np.asarray(obj, float)
    L = fit_dlt(obj, uv, refine=True) if L is None else L
    lens = _lens_camera(obj, uv, L)
    return (lambda xyz: project(L, xyz)) if lens is None else lens[0]


def lens_supports(obj: np.ndarray, uv: np.ndarray, m: int, min_px: float = 1.0, k: float = 4.5) -> bool:
    """Whether the DLT + k1 camera of the markers other than m puts m where it is: within
    max(min_px, k x their RMS residual) (a plain-DLT leave-one-out flags markers at the image
    edges of a distorting lens; this is the check with the lens). False below LENS_FROM + 1
    markers or when k1 does not fit the others better than the plain DLT."""
    others = np.asarray(uv, float).copy()
    others[m] = np.nan
    if int(np.all(np.isfinite(others), axis=1).sum()) < LENS_FROM:
        return False
    try:
        lens = _lens_camera(obj, others, fit_dlt(obj, others, refine=True))
    except CalibrationError:
        return False
    if lens is None:
        return False
    proj, rms_lens = lens
    return float(np.linalg.norm(proj(obj[m]) - uv[m])) <= max(min_px, k * rms_lens)
