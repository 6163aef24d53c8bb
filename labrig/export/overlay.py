"""Overlay video: the trial's frames with the tracked paws drawn on, for checking by eye.

Like the paper's Fig. 8: in each camera a paw is a filled circle where that
camera's own tracking gave its position (status detected, predicted or
corrected) and a hollow circle where the position was inferred: remapped -
taken over from the pair camera / the other side through the 3D point (status
remapped) -, interpolated over a short gap between two detections (status
interpolated), or, in a camera with no 2D position, the run's 3D point
projected with the calibration. Lost cells draw nothing; a missing frame is
shown grey.

One camera, or a 2x2 montage of four, written as Motion-JPEG AVI with
cv2.VideoWriter. :func:`paw_marks` is pure maths; :func:`render_frame` draws
one frame; :func:`write_overlay` does the I/O.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from labrig.geometry.dlt import project
from labrig.geometry.lens import LensDLT
from labrig.errors import TrackingError
from labrig.store.tracks import STATUS, TrackingRun

NONE, FILLED, HOLLOW = 0, 1, 2
OWN = (STATUS["detected"], STATUS["predicted"], STATUS["corrected"])
PAW_BGR = ((40, 40, 230), (230, 120, 30), (60, 200, 60), (30, 220, 230))   # FR red, HR blue, FL green, HL yellow
LABELS = ("FR", "HR", "FL", "HL")


def paw_marks(run: TrackingRun, coefs: np.ndarray | None = None, project_3d: bool = True):
    """Where and how to draw each paw: (uv (F, C, P, 2) px, kind (F, C, P) NONE/FILLED/HOLLOW).

    FILLED where the camera's own status is detected/predicted/corrected,
    HOLLOW where it is remapped, and (``project_3d`` with ``coefs`` (C, 11))
    HOLLOW at the projected 3D point where the camera has no 2D position
    (through the lens model when ``coefs`` is a LensDLT: RigCalibration.lens_coefs).
    """
    uv = run.xy.astype(np.float64).copy()
    has = np.all(np.isfinite(uv), axis=-1)
    kind = np.zeros(run.status.shape, np.uint8)
    kind[has & np.isin(run.status, OWN)] = FILLED
    kind[has & np.isin(run.status, (STATUS["remapped"], STATUS["interpolated"]))] = HOLLOW
    if project_3d and coefs is not None:
        if not isinstance(coefs, LensDLT):
            coefs = np.asarray(coefs, dtype=float)
        if coefs.shape != (run.n_cameras, 11):
            raise TrackingError(f"coefficients {coefs.shape} do not match {run.n_cameras} cameras")
        proj = project(coefs, run.xyz.astype(np.float64))           # (F, P, C, 2)
        proj = proj.transpose(0, 2, 1, 3)                            # (F, C, P, 2)
        fill = (kind == NONE) & ~has & np.all(np.isfinite(proj), axis=-1) \
            & (run.status != STATUS["missing_frame"])
        uv[fill] = proj[fill]
        kind[fill] = HOLLOW
    return uv, kind


def draw_marks(img: np.ndarray, uv: np.ndarray, kind: np.ndarray, scale: float = 1.0,
               radius: int = 7) -> np.ndarray:
    """Draw the P paw marks of one camera on a BGR image (in place; returns it)."""
    for p in range(uv.shape[0]):
        if kind[p] == NONE:
            continue
        x, y = uv[p] * scale
        if not (np.isfinite(x) and np.isfinite(y)):
            continue
        centre = (int(round(x)), int(round(y)))
        color = PAW_BGR[p % len(PAW_BGR)]
        cv2.circle(img, centre, radius, color, -1 if kind[p] == FILLED else 2, cv2.LINE_AA)
    return img


def _tile(frame_rgb, uv, kind, missing, size, scale, label, radius) -> np.ndarray:
    w, h = size
    if missing or frame_rgb is None:
        img = np.full((h, w, 3), 90, np.uint8)
        cv2.putText(img, "missing frame", (10, h // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1)
    else:
        img = cv2.cvtColor(np.ascontiguousarray(frame_rgb), cv2.COLOR_RGB2BGR)
        if scale != 1.0:
            img = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        draw_marks(img, uv, kind, scale, radius)
    cv2.putText(img, label, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def draw_legend(img: np.ndarray) -> np.ndarray:
    """Paw colours and 'filled = own camera, hollow = remapped' along the bottom edge (in place)."""
    h = img.shape[0]
    x = 8
    for p, label in enumerate(LABELS):
        cv2.circle(img, (x + 5, h - 12), 5, PAW_BGR[p], -1, cv2.LINE_AA)
        cv2.putText(img, label, (x + 14, h - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        x += 48
    cv2.putText(img, "filled: own cameras  hollow: remapped", (x + 6, h - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                (255, 255, 255), 1, cv2.LINE_AA)
    return img


def render_frame(frames_rgb, uv_f, kind_f, missing_f, cams: list[int], names: list[str], size_wh,
                 scale: float, frame: int, radius: int = 7, legend: bool = True) -> np.ndarray:
    """One output frame (BGR): a single camera, or a 2x2 montage of up to four cameras."""
    w, h = int(round(size_wh[0] * scale)), int(round(size_wh[1] * scale))
    tiles = [_tile(frames_rgb[i], uv_f[c], kind_f[c], missing_f[i], (w, h), scale,
                   f"{names[c]}  frame {frame}", radius) for i, c in enumerate(cams)]
    if legend:
        draw_legend(tiles[-1])
    if len(tiles) == 1:
        return tiles[0]
    while len(tiles) < 4:
        tiles.append(np.zeros((h, w, 3), np.uint8))
    return np.vstack([np.hstack(tiles[:2]), np.hstack(tiles[2:4])])


def _cameras(camera, names: list[str]) -> list[int]:
    if camera in (None, "montage"):
        if len(names) > 4:
            raise TrackingError(f"a montage shows at most 4 cameras; this trial has {len(names)}: pick one")
        return list(range(len(names)))
    if isinstance(camera, str) and camera in names:
        return [names.index(camera)]
    try:
        i = int(camera) - 1
    except (TypeError, ValueError):
        raise TrackingError(f"no camera {camera!r}; expected 'montage', 1..{len(names)} or one of "
                            f"{', '.join(names)}") from None
    if not 0 <= i < len(names):
        raise TrackingError(f"no camera {camera!r}; the trial has cameras 1..{len(names)}")
    return [i]


def write_overlay(reader, run: TrackingRun, out_path: str | Path, *, camera="montage",
                  frames: slice | None = None, scale: float | None = None, fps: float = 25.0,
                  project_3d: bool = True, progress=None) -> tuple[Path, int]:
    """Write the overlay video of an open TrialReader's frames; returns (path, frames written)."""
    names = reader.camera_names
    if run.n_cameras != len(names) or run.n_frames != reader.n_frames:
        raise TrackingError(f"tracking run ({run.n_frames} frames x {run.n_cameras} cameras) does not match "
                            f"the trial ({reader.n_frames} x {len(names)})")
    cams = _cameras(camera, names)
    scale = (0.5 if len(cams) > 1 else 1.0) if scale is None else float(scale)
    if not 0.05 <= scale <= 4:
        raise TrackingError(f"scale must be within 0.05..4, got {scale}")
    if not fps > 0:
        raise TrackingError(f"fps must be positive, got {fps}")
    spec = reader.cameras[cams[0]]
    if any((reader.cameras[c].width, reader.cameras[c].height) != (spec.width, spec.height) for c in cams):
        raise TrackingError("a montage needs cameras of one image size")
    calib = reader.calibration
    uv, kind = paw_marks(run, None if calib is None else calib.lens_coefs, project_3d)
    missing = np.stack([reader.missing(c) for c in range(len(names))])
    idx = range(run.n_frames)[frames] if frames is not None else range(run.n_frames)
    if len(idx) == 0:
        raise TrackingError("no frames selected for the overlay video")
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = None
    n = 0
    try:
        for k, f in enumerate(idx):
            imgs = [None if missing[c, f] else reader.rgb(c, f) for c in cams]
            img = render_frame(imgs, uv[f], kind[f], [bool(missing[c, f]) for c in cams], cams, names,
                               (spec.width, spec.height), scale, f)
            if writer is None:
                writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"MJPG"), fps,
                                         (img.shape[1], img.shape[0]))
                if not writer.isOpened():
                    raise TrackingError(f"OpenCV cannot open a MJPG video writer for {out}")
            writer.write(img)
            n += 1
            if progress is not None:
                progress(k + 1, len(idx))
    finally:
        if writer is not None:
            writer.release()
    return out, n
