"""Residual reports of a calibration and the rig calibration directory on disk.

A calibration is only trustworthy when its residuals have been looked at:
the text report lists per camera the RMS residual, the noise estimate, the
markers the leave-one-out analysis flags, and per marker the residual; the
3D section reconstructs every marker from all cameras that see it and gives
its distance to the object file's position in mm. One PNG per camera draws
the marker positions used (green circles) and their reprojections (red
crosses), flagged markers in magenta.

Calibration directory (CALDIR): DLTcoefs.csv (labrig convention: upper-left
origin, 0-based, + its .convention.json sidecar), calibration.json
(RigCalibration.to_json), points.csv (camera,marker,x,y used), report.txt,
report_<camera>.png.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from labrig.calibrate.gates import rig_gates
from labrig.calibrate.io import write_atomic, write_dlt_csv, write_points_csv
from labrig.geometry.calibration import RigCalibration
from labrig.errors import CalibrationError
from labrig.store.caldir import CALIBRATION_FILE, load_caldir  # noqa: F401 (load_caldir re-exported)


def marker_3d_errors(cal: RigCalibration, uv: np.ndarray) -> np.ndarray:
    """(M,) mm distance between each marker reconstructed from (C, M, 2) and its object position."""
    xyz, _, _ = cal.reconstruct(np.swapaxes(np.asarray(uv, float), 0, 1))
    return np.linalg.norm(xyz - cal.object_points, axis=1)


def text_report(cal: RigCalibration, fits) -> str:
    lines = [f"labrig calibration  {cal.created}", f"source: {cal.source}",
             f"image size: {cal.image_size[0]}x{cal.image_size[1]} px; coefficients: upper-left origin, 0-based",
             f"object: {len(cal.object_points)} markers", ""]
    lines.append("quality gates (rms <= 1 px, >= 12 markers, no flagged marker):")
    lines += ["  " + g.line() for g in rig_gates(fits, cal.image_size)]
    if cal.override:
        lines.append(f"  accepted by override: {cal.override}")
    for f in fits:
        if f.distortion is not None or (f.model_loo and np.isfinite(f.model_loo.get("loo_distorted", np.nan))):
            ml = f.model_loo or {}
            tried = ", ".join(f"{k} {v:.3f}" for k, v in ml.get("loo_models", {}).items())
            lines.append(f"  {f.name}: lens model "
                         f"{'DLT + ' + ml.get('model', 'distortion') if f.distortion is not None else 'plain DLT'} "
                         f"(leave-one-out rms plain {ml.get('loo_plain', np.nan):.3f} px, "
                         f"with distortion {tried or format(ml.get('loo_distorted', np.nan), '.3f')} px)")
    lines.append("")
    lines.append(f"{'camera':10s} {'markers':>7s} {'rms px':>8s} {'sigma px':>9s} {'max px':>7s}  flagged (leave-one-out)")
    for f in fits:
        e = np.linalg.norm(f.errors, axis=1)
        lines.append(f"{f.name:10s} {f.n_markers:7d} {f.rms:8.3f} {f.sigma:9.3f} {np.nanmax(e):7.3f}  "
                     f"{', '.join(map(str, f.flagged)) or '-'}")
    uv = np.array([f.uv for f in fits])
    e3 = marker_3d_errors(cal, uv)
    lines += ["", f"3D: markers reconstructed from >= 2 cameras: {int(np.isfinite(e3).sum())}; "
              f"error vs object file: RMS {np.sqrt(np.nanmean(e3 ** 2)):.3f} mm, max {np.nanmax(e3):.3f} mm"
              if np.isfinite(e3).any() else "3D: no marker seen by 2 cameras"]
    for f in fits:
        lines += ["", f"camera {f.name}: marker  status           x         y      du      dv   |e|  loo-pred  rms-drop"]
        for m in range(len(f.uv)):
            if not np.isfinite(f.uv[m, 0]):
                lines.append(f"  {m + 1:4d}  {f.status[m]:15s}")
                continue
            du, dv = f.errors[m]
            flag = "  FLAGGED" if f.loo["flagged"][m] else ""
            lines.append(f"  {m + 1:4d}  {f.status[m]:15s} {f.uv[m, 0]:9.2f} {f.uv[m, 1]:9.2f} "
                         f"{du:7.3f} {dv:7.3f} {np.hypot(du, dv):5.2f} {f.loo['pred_error'][m]:9.2f} "
                         f"{f.loo['rms_drop'][m]:9.3f}{flag}")
    return "\n".join(lines) + "\n"


def residual_png(image: np.ndarray | None, fit, image_size: tuple[int, int], scale: float = 10.0) -> np.ndarray:
    """(H, W, 3) BGR u8 picture of one camera: used positions vs reprojections.

    The residual vector is also drawn ``scale`` times magnified (yellow).
    With no image a dark canvas of image_size is used.
    """
    W, H = image_size
    if image is None:
        canvas = np.full((H, W, 3), 40, np.uint8)
    else:
        img = np.asarray(image)
        canvas = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
        canvas = (canvas * 0.6).astype(np.uint8)
    proj = fit.uv + fit.errors
    for m in range(len(fit.uv)):
        if not np.isfinite(fit.uv[m, 0]):
            continue
        p = tuple(int(round(v)) for v in fit.uv[m])
        q = tuple(int(round(v)) for v in proj[m])
        big = tuple(int(round(v)) for v in fit.uv[m] + scale * fit.errors[m])
        flagged = bool(fit.loo["flagged"][m])
        cv2.circle(canvas, p, 7, (255, 0, 255) if flagged else (0, 255, 0), 1, cv2.LINE_AA)
        cv2.drawMarker(canvas, q, (0, 0, 255), cv2.MARKER_CROSS, 9, 1)
        cv2.line(canvas, p, big, (0, 255, 255), 1, cv2.LINE_AA)
        cv2.putText(canvas, str(m + 1), (p[0] + 8, p[1] - 6), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    (255, 0, 255) if flagged else (255, 255, 255), 1, cv2.LINE_AA)
    cv2.putText(canvas, f"{fit.name}: rms {fit.rms:.3f} px, {fit.n_markers} markers, "
                f"residuals x{scale:g} (yellow)", (10, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                (255, 255, 255), 1, cv2.LINE_AA)
    return canvas


def save_caldir(caldir, cal: RigCalibration, fits, images: dict | None = None, force: bool = False,
                report_only: bool = False) -> Path:
    """Write a rig calibration directory (see the module docstring); returns its path.

    An existing calibration directory is never overwritten unless ``force``.
    report_only: write the reports but not the calibration (it failed its gates).
    """
    caldir = Path(caldir)
    if (caldir / "calibration.json").exists() and not force:
        raise CalibrationError(f"{caldir} already holds a calibration; choose another directory or "
                               "overwrite it with --force")
    if caldir.exists() and not caldir.is_dir():
        raise CalibrationError(f"{caldir} exists and is not a directory")
    try:
        caldir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CalibrationError(f"cannot create calibration directory {caldir}: {exc}") from exc
    if report_only:
        write_atomic(caldir / "report.txt", text_report(cal, fits))
        write_points_csv(caldir / "points.csv", np.array([f.uv for f in fits]), cal.camera_names)
        return caldir
    write_dlt_csv(caldir / "DLTcoefs.csv", cal.coefs, origin="upper-left",
                  height=cal.image_size[1], camera_names=cal.camera_names)
    write_atomic(caldir / CALIBRATION_FILE, cal.to_json())
    write_points_csv(caldir / "points.csv", np.array([f.uv for f in fits]), cal.camera_names)
    write_atomic(caldir / "report.txt", text_report(cal, fits))
    for f in fits:
        img = None if images is None else images.get(f.name)
        png = residual_png(img, f, cal.image_size)
        if not cv2.imwrite(str(caldir / f"report_{f.name}.png"), png):
            raise CalibrationError(f"could not write {caldir / f'report_{f.name}.png'}")
    return caldir
