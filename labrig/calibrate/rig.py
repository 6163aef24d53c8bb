"""Calibrating a whole rig: images -> named markers -> per-camera DLT -> RigCalibration.

This is the core the ``labrig calibrate`` command and the terminal-UI screen
call; it does no file I/O (images arrive as arrays). Steps per camera:
debayer (when a Bayer pattern is given) and check the image size, detect the
balls, name them from the marked markers (labrig.calibrate.markers), fit the
DLT (normalised linear + optional reprojection refinement), then residuals
and the leave-one-out analysis.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.calibrate._debayer import debayer
from labrig.calibrate.distortion import MODELS, choose_model, project_distorted
from labrig.calibrate.finding import find_markers_scaled
from labrig.geometry.fit import fit_dlt, leave_one_out, rms_residual, validate_object_points
from labrig.calibrate.gates import rig_gates
from labrig.geometry.calibration import RigCalibration
from labrig.calibrate.outliers import find_outliers
from labrig.errors import CalibrationError


@dataclasses.dataclass
class CameraFit:
    """One camera's calibration result and its diagnostics (pixels)."""
    name: str
    coefs: np.ndarray            # (11,) labrig convention
    uv: np.ndarray               # (M, 2) marker positions used, NaN = not seen
    errors: np.ndarray           # (M, 2) reprojected - observed
    rms: float                   # RMS over all u and v (DLTcal's residual)
    sigma: float                 # sqrt(SSE / (2M - 11)): the noise estimate
    loo: dict                    # labrig.geometry.fit.leave_one_out output
    status: list[str]            # per marker: marked / marked+snapped / found / given, or why not used
    distortion: np.ndarray | None = None   # (7,) lens model (labrig.calibrate.distortion), None = plain
    predicted: np.ndarray | None = None    # (M, 2) every marker's position by the fit
    model_loo: dict | None = None          # leave-one-out RMS of the plain and the distortion model

    @property
    def n_markers(self) -> int:
        return int(np.all(np.isfinite(self.uv), axis=1).sum())

    @property
    def flagged(self) -> list[int]:
        """1-based ids of markers the leave-one-out analysis flags."""
        return [int(i) + 1 for i in np.flatnonzero(self.loo["flagged"])]


def prepare_image(image: np.ndarray, bayer: str | None, image_size: tuple[int, int] | None,
                  name: str = "image") -> np.ndarray:
    """RGB (or grey) calibration image, debayered if ``bayer``; checks its size (W, H)."""
    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise CalibrationError(f"{name}: calibration images must be 8-bit, got {img.dtype}")
    if image_size is not None and (img.shape[1], img.shape[0]) != tuple(image_size):
        raise CalibrationError(
            f"{name}: image is {img.shape[1]}x{img.shape[0]}, expected {image_size[0]}x{image_size[1]}")
    if img.ndim == 2 and bayer:
        return debayer(img, bayer)
    return img


def fit_camera(name: str, object_points: np.ndarray, uv: np.ndarray, refine: bool = True,
               status: list[str] | None = None, distortion: bool = True) -> CameraFit:
    """Fit one camera to (M, 2) marker positions (NaN = not seen) with diagnostics.

    distortion: offer the lens-distortion model (kept when it lowers the
    leave-one-out error, labrig.calibrate.distortion.choose_model)."""
    try:
        if refine:
            L, d, model_loo = choose_model(object_points, uv, allow=distortion)
        else:
            L, d, model_loo = fit_dlt(object_points, uv, refine=False), None, None
        loo = leave_one_out(object_points, uv, refine=False)
        several = find_outliers(object_points, uv)
        loo["flagged"] = loo["flagged"] | several["flagged"]
        loo["swaps"] = several["swaps"]
    except CalibrationError as exc:
        raise CalibrationError(f"camera {name}: {exc}") from exc
    pred = project_distorted(L, d, np.asarray(object_points, float))
    err = pred - np.asarray(uv, float)
    seen = np.all(np.isfinite(uv), axis=1)
    status = status or ["given" if s else "not given" for s in seen]
    n_lens = 0 if d is None else len(MODELS.get((model_loo or {}).get("model", ""), MODELS["k1 k2 p1 p2"]))
    return CameraFit(name, L, np.asarray(uv, float), err, rms_residual(err),
                     rms_residual(err, 11 + n_lens), loo, status, d, pred, model_loo)


def find_markers(image: np.ndarray, object_points: np.ndarray, seeds: np.ndarray,
                 detect: bool = True, ball_diameter=None, **_ignored):
    """(uv (M, 2), status) for one prepared image from marked seeds (M, 2) (NaN = unmarked).

    Every marker is predicted from the seeds' camera and looked for at its
    predicted size (labrig.calibrate.finding); ball_diameter (mm, per marker or
    one) comes from the object file's 4th column, else it is estimated.
    With ``detect=False`` the marked positions are used as they are (manual marking).
    """
    seeds = np.asarray(seeds, dtype=float)
    if not detect:
        return seeds.copy(), ["marked" if np.isfinite(s[0]) else "not marked" for s in seeds]
    uv, status, _ = find_markers_scaled(image, object_points, seeds, ball_diameter)
    return uv, status


def calibrate_rig(object_points: np.ndarray, uv: np.ndarray, camera_names: list[str],
                  image_size: tuple[int, int], refine: bool = True, source: str = "",
                  status: list[list[str]] | None = None, distortion: bool = True):
    """(RigCalibration, [CameraFit]) from (C, M, 2) marker positions, NaN = not seen."""
    obj = validate_object_points(object_points, "calibration object")
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 3 or uv.shape[0] != len(camera_names) or uv.shape[1:] != (len(obj), 2):
        raise CalibrationError(
            f"marker positions must be ({len(camera_names)} cameras, {len(obj)} markers, 2), got {uv.shape}")
    if len(set(camera_names)) != len(camera_names):
        raise CalibrationError(f"camera names must be unique, got {camera_names}")
    W, H = image_size
    for c, name in enumerate(camera_names):
        p = uv[c][np.all(np.isfinite(uv[c]), axis=1)]
        if len(p) and ((p < -0.5).any() or (p[:, 0] > W - 0.5).any() or (p[:, 1] > H - 0.5).any()):
            raise CalibrationError(f"camera {name}: marker positions lie outside the {W}x{H} image")
    fits = [fit_camera(n, obj, uv[c], refine, None if status is None else status[c], distortion)
            for c, n in enumerate(camera_names)]
    res = np.array([np.linalg.norm(f.errors, axis=1) for f in fits])
    dist = None
    if any(f.distortion is not None for f in fits):
        dist = np.array([f.distortion if f.distortion is not None else np.zeros(7) for f in fits])
    cal = RigCalibration(coefs=np.array([f.coefs for f in fits]), camera_names=list(camera_names),
                         image_size=(W, H), object_points=obj, rms=np.array([f.rms for f in fits]),
                         marker_residuals=res, source=source, distortion=dist,
                         gates=[g.to_dict() for g in rig_gates(fits, (W, H))])
    return cal, fits


def calibrate_images(images: dict, object_points: np.ndarray, seeds: np.ndarray,
                     bayer: str | None = "RGGB", image_size: tuple[int, int] | None = None,
                     detect: bool = True, refine: bool = True, snap_px: float = 10.0, source: str = "",
                     ball_diameter=None, distortion: bool = True, found: dict | None = None):
    """The whole calibration from images: what the CLI and the terminal UI call.

    images: {camera name: (H, W) Bayer/grey or (H, W, 3) RGB u8}, in camera
    order; seeds: (C, M, 2) marked markers (NaN = unmarked; >= 6 per camera
    unless detect=False, then all positions used as given). image_size (W, H)
    defaults to the first image's; every image must have it. found: {camera name:
    (uv, status)} from :func:`find_markers` on these seeds already (the TUI's snap),
    used instead of finding that camera's markers again.
    Returns (RigCalibration, [CameraFit], {name: prepared RGB/grey image}).
    """
    names = list(images)
    if not names:
        raise CalibrationError("no calibration images given")
    obj = validate_object_points(object_points, "calibration object")
    seeds = np.asarray(seeds, dtype=float)
    if seeds.shape != (len(names), len(obj), 2):
        raise CalibrationError(
            f"marked points must be ({len(names)} cameras, {len(obj)} markers, 2), got {seeds.shape}")
    first = np.asarray(images[names[0]])
    size = tuple(image_size) if image_size is not None else (first.shape[1], first.shape[0])
    prepared = {n: prepare_image(images[n], bayer, size, name=f"camera {n}") for n in names}
    uv, status = [], []
    for c, n in enumerate(names):
        if found and n in found:
            u, s = np.asarray(found[n][0], float), list(found[n][1])
            if u.shape != (len(obj), 2) or len(s) != len(obj):
                raise CalibrationError(f"camera {n}: found markers must be ({len(obj)}, 2), got {u.shape}")
            uv.append(u)
            status.append(s)
            continue
        try:
            u, s = find_markers(prepared[n], obj, seeds[c], detect=detect, ball_diameter=ball_diameter)
        except CalibrationError as exc:
            raise CalibrationError(f"camera {n}: {exc}") from exc
        uv.append(u)
        status.append(s)
    cal, fits = calibrate_rig(obj, np.array(uv), names, size, refine=refine, source=source, status=status,
                              distortion=distortion)
    return cal, fits, prepared
