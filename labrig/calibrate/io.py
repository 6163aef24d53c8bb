"""Calibration files: DLT coefficient CSVs, object files, marked points, rig directories.

Inside labrig pixels are 0-based with an upper-left origin (x right, y down).
Other tools disagree, so every conversion happens here and is explicit:

* ``origin="upper-left"``: DLTdv8, easyWand6 (default), labrig. u = x, v = y.
* ``origin="lower-left"``: DLTdv7 and older, argus, the paper's own code.
  labrig defines it exactly as **u = x, v = H - y** (H = image height in
  pixels, x, y labrig's 0-based pixels), which is what the paper's code did
  with H = 700. Converting coefficients is an involution:
  L5..L7 -> H*L9..L11 - L5..L7, L8 -> H - L8.
* ``pixel_base``: MATLAB tools (DLTdv, easyWand) number pixels from 1.
  ``pixel_base=b`` adds b to both coordinates *after* the origin choice:
  upper-left (x + b, y + b), lower-left (x + b, H - y + b).
  Pass ``pixel_base=1`` for such files when you know the tool wrote 1-based
  pixels; labrig itself always writes 0.

A coefficient CSV is 11 rows (L1..L11) x N camera columns, comma separated,
no header. Because it cannot say which convention it uses, labrig writes a
sidecar ``<file>.convention.json`` next to each CSV it writes and refuses to
read a CSV whose sidecar contradicts the ``origin`` asked for.
"""
from __future__ import annotations

import csv
import json
import os
from pathlib import Path

import numpy as np

from labrig.calibrate.fit import validate_object_points
from labrig.errors import CalibrationError

ORIGINS = ("upper-left", "lower-left")


def _check_origin(origin: str) -> str:
    if origin not in ORIGINS:
        raise CalibrationError(f"origin must be one of {', '.join(ORIGINS)}, got {origin!r}")
    return origin


def flip_origin(coefs: np.ndarray, height: float) -> np.ndarray:
    """Coefficients for v' = height - v (upper-left <-> lower-left; its own inverse)."""
    L = np.array(coefs, dtype=float)
    if height is None or not np.isfinite(height) or height <= 0:
        raise CalibrationError(f"converting the image origin needs the image height, got {height!r}")
    L[..., 4:7] = height * L[..., 8:11] - L[..., 4:7]
    L[..., 7] = height - L[..., 7]
    return L


def shift_pixels(coefs: np.ndarray, du: float, dv: float) -> np.ndarray:
    """Coefficients for u' = u + du, v' = v + dv (e.g. 0-based -> 1-based: du = dv = 1)."""
    L = np.array(coefs, dtype=float)
    L[..., 0:3] += du * L[..., 8:11]
    L[..., 3] += du
    L[..., 4:7] += dv * L[..., 8:11]
    L[..., 7] += dv
    return L


def to_labrig(coefs: np.ndarray, origin: str, height: float | None, pixel_base: int = 0) -> np.ndarray:
    """Coefficients in a foreign convention -> labrig's (upper-left, 0-based)."""
    _check_origin(origin)
    L = shift_pixels(coefs, -pixel_base, -pixel_base) if pixel_base else np.array(coefs, dtype=float)
    return flip_origin(L, height) if origin == "lower-left" else L


def from_labrig(coefs: np.ndarray, origin: str, height: float | None, pixel_base: int = 0) -> np.ndarray:
    """labrig coefficients -> a foreign convention (inverse of :func:`to_labrig`)."""
    L = np.array(coefs, dtype=float)
    if _check_origin(origin) == "lower-left":
        L = flip_origin(L, height)
    return shift_pixels(L, pixel_base, pixel_base) if pixel_base else L


def _sidecar(path: Path) -> Path:
    return path.with_name(path.name + ".convention.json")


def write_dlt_csv(path, coefs: np.ndarray, origin: str, height: float | None = None,
                  pixel_base: int = 0, camera_names: list[str] | None = None) -> Path:
    """Write labrig (C, 11) coefficients as an 11 x C CSV in the given convention."""
    path = Path(path)
    L = np.atleast_2d(np.asarray(coefs, dtype=float))
    out = from_labrig(L, origin, height, pixel_base)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        for row in out.T:
            w.writerow([repr(float(v)) for v in row])
    side = {"format": "DLT coefficients, 11 rows (L1..L11) x cameras, no header",
            "origin": origin, "pixel_base": pixel_base, "image_height": height,
            "definition": "upper-left: u = x + b, v = y + b; lower-left: u = x + b, v = H - y + b "
                          "(x, y 0-based labrig pixels, H = image_height, b = pixel_base)",
            "camera_names": camera_names}
    _sidecar(path).write_text(json.dumps(side, indent=1))
    return path


def read_dlt_csv(path, origin: str, height: float | None = None, pixel_base: int = 0) -> np.ndarray:
    """(C, 11) labrig coefficients from an 11 x C CSV written in ``origin``."""
    path = Path(path)
    _check_origin(origin)
    try:
        rows = [r for r in csv.reader(open(path, newline="")) if any(c.strip() for c in r)]
    except OSError as exc:
        raise CalibrationError(f"cannot read DLT coefficients {path}: {exc}") from exc
    if len(rows) != 11:
        raise CalibrationError(f"{path}: a DLT coefficient file has 11 rows, found {len(rows)}")
    if len({len(r) for r in rows}) != 1:
        raise CalibrationError(f"{path}: rows have different numbers of columns")
    try:
        L = np.array([[float(c) for c in r] for r in rows]).T
    except ValueError as exc:
        raise CalibrationError(f"{path}: non-numeric value ({exc}); the file must have no header") from exc
    if not np.all(np.isfinite(L)):
        raise CalibrationError(f"{path}: coefficients contain NaN or inf")
    side = _sidecar(path)
    if side.exists():
        meta = json.loads(side.read_text())
        if meta.get("origin") != origin or int(meta.get("pixel_base", 0)) != pixel_base:
            raise CalibrationError(
                f"{path}: its sidecar says origin={meta.get('origin')}, pixel_base={meta.get('pixel_base')}, "
                f"but origin={origin}, pixel_base={pixel_base} was asked for")
    return to_labrig(L, origin, height, pixel_base)


def read_object_csv(path) -> np.ndarray:
    """(M, 3) marker positions (mm) from a DLTcal-style object file.

    Format: one header row, then ``x,y,z`` per marker in marker-id order
    (row 1 is marker 1). Raises CalibrationError on a missing header, wrong
    column count, non-numbers, NaN, duplicates, or coplanar/collinear markers.
    """
    path = Path(path)
    try:
        rows = [r for r in csv.reader(open(path, newline="")) if any(c.strip() for c in r)]
    except OSError as exc:
        raise CalibrationError(f"cannot read calibration object {path}: {exc}") from exc
    if not rows:
        raise CalibrationError(f"{path}: calibration object file is empty")
    try:
        [float(c) for c in rows[0]]
        raise CalibrationError(f"{path}: first row is numeric; an object file starts with one header row (x,y,z)")
    except ValueError:
        pass
    pts = []
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != 3:
            raise CalibrationError(f"{path} line {i}: expected 3 columns x,y,z, found {len(r)}")
        try:
            pts.append([float(c) for c in r])
        except ValueError as exc:
            raise CalibrationError(f"{path} line {i}: not a number ({exc})") from exc
    return validate_object_points(np.array(pts, dtype=float).reshape(-1, 3), what=str(path))


def write_object_csv(path, xyz: np.ndarray) -> Path:
    path = Path(path)
    xyz = validate_object_points(xyz)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["x_mm", "y_mm", "z_mm"])
        for p in xyz:
            w.writerow([repr(float(v)) for v in p])
    return path


def read_points_csv(path, camera_names: list[str], n_markers: int) -> np.ndarray:
    """(C, M, 2) marked marker positions from a ``camera,marker,x,y`` CSV, NaN where absent.

    ``camera`` is a camera name or its 1-based number, ``marker`` the 1-based
    marker id (row of the object file), x, y labrig pixels (0-based,
    upper-left). A header row is optional. The same (camera, marker) twice,
    NaN, unknown cameras or marker ids outside 1..M raise CalibrationError.
    """
    path = Path(path)
    try:
        rows = [r for r in csv.reader(open(path, newline="")) if any(c.strip() for c in r)]
    except OSError as exc:
        raise CalibrationError(f"cannot read marked points {path}: {exc}") from exc
    if rows and [c.strip().lower() for c in rows[0]] == ["camera", "marker", "x", "y"]:
        rows = rows[1:]
        start = 2
    else:
        start = 1
    out = np.full((len(camera_names), n_markers, 2), np.nan)
    for i, r in enumerate(rows, start=start):
        if len(r) != 4:
            raise CalibrationError(f"{path} line {i}: expected camera,marker,x,y, found {len(r)} columns")
        cam = r[0].strip()
        if cam in camera_names:
            c = camera_names.index(cam)
        elif cam.isdigit() and 1 <= int(cam) <= len(camera_names):
            c = int(cam) - 1
        else:
            raise CalibrationError(f"{path} line {i}: unknown camera {cam!r} (have {', '.join(camera_names)})")
        try:
            m = int(r[1])
            x, y = float(r[2]), float(r[3])
        except ValueError as exc:
            raise CalibrationError(f"{path} line {i}: bad marker id or coordinate ({exc})") from exc
        if not 1 <= m <= n_markers:
            raise CalibrationError(f"{path} line {i}: marker {m} outside 1..{n_markers}")
        if not (np.isfinite(x) and np.isfinite(y)):
            raise CalibrationError(f"{path} line {i}: marker {m} of {camera_names[c]} has NaN/inf position")
        if np.isfinite(out[c, m - 1, 0]):
            raise CalibrationError(f"{path} line {i}: marker {m} of {camera_names[c]} given twice")
        out[c, m - 1] = (x, y)
    return out


def write_points_csv(path, uv: np.ndarray, camera_names: list[str]) -> Path:
    """Write (C, M, 2) marker positions as ``camera,marker,x,y`` (finite ones only)."""
    path = Path(path)
    uv = np.asarray(uv, dtype=float)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["camera", "marker", "x", "y"])
        for c, name in enumerate(camera_names):
            for m in range(uv.shape[1]):
                if np.all(np.isfinite(uv[c, m])):
                    w.writerow([name, m + 1, f"{uv[c, m, 0]:.4f}", f"{uv[c, m, 1]:.4f}"])
    return path


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def read_image(path: Path):
    """u8 image as (H, W) raw/grey or (H, W, 3) RGB numpy array (PNG/TIFF/... through OpenCV, or .npy)."""
    import cv2      # heavy, and only for image files

    if not path.is_file():
        raise CalibrationError(f"no such image file: {path}")
    if path.suffix.lower() == ".npy":
        try:
            img = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            raise CalibrationError(f"cannot read image {path}: not a numpy array file ({exc})") from exc
    else:
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise CalibrationError(f"cannot read image {path}")
        if img.ndim == 3:
            img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2RGB)
    if img.dtype != np.uint8 or img.ndim not in (2, 3):
        raise CalibrationError(f"{path}: need an 8-bit grey, Bayer or RGB image, got {img.shape} {img.dtype}")
    return img
