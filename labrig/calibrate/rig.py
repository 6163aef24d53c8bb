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
from labrig.calibrate.fit import fit_dlt, leave_one_out, marker_errors, rms_residual, validate_object_points
from labrig.calibrate.markers import detect_balls, estimate_ball_colour, match_markers
from labrig.geometry.calibration import RigCalibration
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
    loo: dict                    # labrig.calibrate.fit.leave_one_out output
    status: list[str]            # per marker: marked / marked+snapped / found / not found / given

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
               status: list[str] | None = None) -> CameraFit:
    """Fit one camera's DLT to (M, 2) marker positions (NaN = not seen) with diagnostics."""
    try:
        L = fit_dlt(object_points, uv, refine=refine)
        loo = leave_one_out(object_points, uv, refine=False)
    except CalibrationError as exc:
        raise CalibrationError(f"camera {name}: {exc}") from exc
    err = marker_errors(L, object_points, uv)
    seen = np.all(np.isfinite(uv), axis=1)
    status = status or ["given" if s else "not found" for s in seen]
    return CameraFit(name, L, np.asarray(uv, float), err, rms_residual(err), rms_residual(err, 11), loo, status)


def find_markers(image: np.ndarray, object_points: np.ndarray, seeds: np.ndarray,
                 detect: bool = True, snap_px: float = 10.0, colour="auto", **detect_kw):
    """(uv (M, 2), status) for one prepared image from marked seeds (M, 2) (NaN = unmarked).

    colour: "auto" = the median colour of the marked balls (colour images),
    None = white balls (min over RGB), or (r, g, b).
    With ``detect=False`` the marked positions are used as they are (manual marking).
    """
    seeds = np.asarray(seeds, dtype=float)
    if not detect:
        return seeds.copy(), ["marked" if np.isfinite(s[0]) else "not found" for s in seeds]
    if isinstance(colour, str) and colour == "auto":
        colour = estimate_ball_colour(image, seeds)
        if colour is not None and max(colour) < 1.0:
            raise CalibrationError("the marked markers sit on black pixels: is this the right image "
                                   "(and the marks on the balls)?")
    dets = detect_balls(image, colour=colour, **detect_kw)
    H, W = image.shape[:2]
    return match_markers(object_points, seeds, dets, (W, H), snap_px=snap_px)


def calibrate_rig(object_points: np.ndarray, uv: np.ndarray, camera_names: list[str],
                  image_size: tuple[int, int], refine: bool = True, source: str = "",
                  status: list[list[str]] | None = None):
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
    fits = [fit_camera(n, obj, uv[c], refine, None if status is None else status[c])
            for c, n in enumerate(camera_names)]
    res = np.array([np.linalg.norm(f.errors, axis=1) for f in fits])
    cal = RigCalibration(coefs=np.array([f.coefs for f in fits]), camera_names=list(camera_names),
                         image_size=(W, H), object_points=obj, rms=np.array([f.rms for f in fits]),
                         marker_residuals=res, source=source)
    return cal, fits


def calibrate_images(images: dict, object_points: np.ndarray, seeds: np.ndarray,
                     bayer: str | None = "RGGB", image_size: tuple[int, int] | None = None,
                     detect: bool = True, refine: bool = True, snap_px: float = 10.0, source: str = ""):
    """The whole calibration from images: what the CLI and the terminal UI call.

    images: {camera name: (H, W) Bayer/grey or (H, W, 3) RGB u8}, in camera
    order; seeds: (C, M, 2) marked markers (NaN = unmarked; >= 6 per camera
    unless detect=False, then all positions used as given). image_size (W, H)
    defaults to the first image's; every image must have it.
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
        try:
            u, s = find_markers(prepared[n], obj, seeds[c], detect=detect, snap_px=snap_px)
        except CalibrationError as exc:
            raise CalibrationError(f"camera {n}: {exc}") from exc
        uv.append(u)
        status.append(s)
    cal, fits = calibrate_rig(obj, np.array(uv), names, size, refine=refine, source=source, status=status)
    return cal, fits, prepared
