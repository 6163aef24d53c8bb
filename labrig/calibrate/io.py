"""Calibration files: DLT coefficient CSVs, object files, marked points, rig directories.

Inside labrig pixels are 0-based with an upper-left origin (x right, y down).
Other tools disagree, so every conversion happens here and is explicit:

* ``origin="upper-left"``: DLTdv8, easyWand6 (default), labrig. u = x, v = y.
* ``origin="lower-left"``: DLTdv7 and older, argus, the paper's own code.
  labrig defines it exactly as **u = x, v = H - y** (H = image height in
  pixels, x, y labrig's 0-based pixels), which is what the paper's code did
  with H = 700. Converting coefficients is an involution:
  L5..L7 -> H*L9..L11 - L5..L7, L8 -> H - L8.
* named conventions (:data:`CONVENTIONS`): labrig, dltdv8 (x + 1, y + 1),
  dltdv7 (exactly u = x + 1, v = H - y), argus and the paper's code
  (x, H - y); ``mirror_u`` converts a camera's coefficients to its
  left-right mirrored image (u' = W - 1 - u) for mirror views.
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

from labrig.geometry.fit import validate_object_points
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


def to_labrig(coefs: np.ndarray, origin: str, height: float | None, pixel_base: int = 0,
              v_base: int | None = None) -> np.ndarray:
    """Coefficients in a foreign convention -> labrig's (upper-left, 0-based).

    ``pixel_base`` is added to u, and to v unless ``v_base`` says otherwise
    (DLTdv7: u = x + 1 but v = H - y, i.e. pixel_base=1, v_base=0).
    """
    _check_origin(origin)
    bu, bv = pixel_base, pixel_base if v_base is None else v_base
    L = shift_pixels(coefs, -bu, -bv) if (bu or bv) else np.array(coefs, dtype=float)
    return flip_origin(L, height) if origin == "lower-left" else L


def from_labrig(coefs: np.ndarray, origin: str, height: float | None, pixel_base: int = 0,
                v_base: int | None = None) -> np.ndarray:
    """labrig coefficients -> a foreign convention (inverse of :func:`to_labrig`)."""
    L = np.array(coefs, dtype=float)
    if _check_origin(origin) == "lower-left":
        L = flip_origin(L, height)
    bu, bv = pixel_base, pixel_base if v_base is None else v_base
    return shift_pixels(L, bu, bv) if (bu or bv) else L


CONVENTIONS: dict[str, tuple[str, int, int, str]] = {
    "labrig": ("upper-left", 0, 0, "u = x, v = y"),
    "dltdv8": ("upper-left", 1, 1, "u = x + 1, v = y + 1 (DLTdv8 / easyWand: MATLAB pixels, image upper-left)"),
    "dltdv7": ("lower-left", 1, 0, "u = x + 1, v = H - y (DLTdv7 and older: 1-based, image flipped; exact)"),
    "argus": ("lower-left", 0, 0, "u = x, v = H - y (argus: lower-left origin; its pixel base is not settled "
                                  "by data, 0 assumed)"),
    "paper": ("lower-left", 0, 0, "u = x, v = H - y with H = 700 (the paper's public code; its cameras 3-4 "
                                  "are mirror views: add --mirror cam3,cam4 for its videos)"),
}
"""Named pixel conventions of DLT coefficient files: (origin, u base, v base, definition).
x, y are labrig's 0-based upper-left pixel centres, H the image height."""


def convention(name: str) -> tuple[str, int, int]:
    """(origin, pixel_base, v_base) of a named convention (see CONVENTIONS)."""
    key = name.lower()
    if key not in CONVENTIONS:
        raise CalibrationError(f"unknown pixel convention {name!r}; expected one of {', '.join(CONVENTIONS)}")
    o, bu, bv, _ = CONVENTIONS[key]
    return o, bu, bv


def mirror_u(coefs: np.ndarray, width: float) -> np.ndarray:
    """Coefficients for the left-right mirrored image: u' = (width - 1) - u (0-based pixel centres).

    For a camera whose stored frames are mirrored relative to its coefficients
    (a view through a mirror, as cameras 3-4 of the paper's public data, or
    frames flipped on save): the result projects into the frames as stored.
    Its own inverse. L1..L3 -> (W-1) L9..L11 - L1..L3, L4 -> (W-1) - L4.
    """
    if width is None or not np.isfinite(width) or width <= 0:
        raise CalibrationError(f"mirroring coefficients needs the image width, got {width!r}")
    L = np.array(coefs, dtype=float)
    w1 = float(width) - 1.0
    L[..., 0:3] = w1 * L[..., 8:11] - L[..., 0:3]
    L[..., 3] = w1 - L[..., 3]
    return L


def apply_mirror(coefs: np.ndarray, camera_names: list[str], mirror: list[str] | None,
                 width: float) -> np.ndarray:
    """Mirror (:func:`mirror_u`) the cameras named (or numbered 1..N) in *mirror*; others unchanged."""
    L = np.array(coefs, dtype=float)
    for m in mirror or []:
        m = m.strip()
        if m in camera_names:
            c = camera_names.index(m)
        elif m.isdigit() and 1 <= int(m) <= len(camera_names):
            c = int(m) - 1
        else:
            raise CalibrationError(f"--mirror {m!r}: no such camera (have {', '.join(camera_names)})")
        L[c] = mirror_u(L[c], width)
    return L


def _sidecar(path: Path) -> Path:
    return path.with_name(path.name + ".convention.json")


def write_dlt_csv(path, coefs: np.ndarray, origin: str, height: float | None = None,
                  pixel_base: int = 0, camera_names: list[str] | None = None, v_base: int | None = None) -> Path:
    """Write labrig (C, 11) coefficients as an 11 x C CSV in the given convention."""
    path = Path(path)
    L = np.atleast_2d(np.asarray(coefs, dtype=float))
    out = from_labrig(L, origin, height, pixel_base, v_base)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        for row in out.T:
            w.writerow([repr(float(v)) for v in row])
    side = {"format": "DLT coefficients, 11 rows (L1..L11) x cameras, no header",
            "origin": origin, "pixel_base": pixel_base, "image_height": height,
            "v_base": pixel_base if v_base is None else v_base,
            "definition": "upper-left: u = x + b, v = y + bv; lower-left: u = x + b, v = H - y + bv "
                          "(x, y 0-based labrig pixels, H = image_height, b = pixel_base, bv = v_base)",
            "camera_names": camera_names}
    _sidecar(path).write_text(json.dumps(side, indent=1))
    return path


def read_dlt_csv(path, origin: str, height: float | None = None, pixel_base: int = 0,
                 v_base: int | None = None) -> np.ndarray:
    """(C, 11) labrig coefficients from an 11 x C CSV written in ``origin`` (see :func:`to_labrig`)."""
    path = Path(path)
    _check_origin(origin)
    try:
        rows = [r for r in csv.reader(open(path, newline="", encoding="utf-8")) if any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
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
        want_v = pixel_base if v_base is None else v_base
        if meta.get("origin") != origin or int(meta.get("pixel_base", 0)) != pixel_base \
                or int(meta.get("v_base", meta.get("pixel_base", 0))) != want_v:
            raise CalibrationError(
                f"{path}: its sidecar says origin={meta.get('origin')}, pixel_base={meta.get('pixel_base')}, "
                f"v_base={meta.get('v_base', meta.get('pixel_base'))}, but origin={origin}, "
                f"pixel_base={pixel_base}, v_base={want_v} was asked for")
    return to_labrig(L, origin, height, pixel_base, v_base)


def read_object_csv(path) -> np.ndarray:
    """(M, 3) marker positions (mm) from a DLTcal-style object file.

    Format: one header row, then ``x,y,z`` per marker in marker-id order
    (row 1 is marker 1), optionally a 4th column: the ball diameter in mm
    (:func:`read_object_file` returns it). Raises CalibrationError on a missing
    header, wrong column count, non-numbers, NaN, duplicates, or coplanar/collinear markers.
    """
    return read_object_file(path)[0]


def read_object_file(path):
    """(xyz (M, 3) mm, ball diameters (M,) mm or None) from an object file."""
    path = Path(path)
    try:
        rows = [r for r in csv.reader(open(path, newline="", encoding="utf-8")) if any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise CalibrationError(f"cannot read calibration object {path}: {exc}") from exc
    if not rows:
        raise CalibrationError(f"{path}: calibration object file is empty")
    try:
        [float(c) for c in rows[0]]
        raise CalibrationError(f"{path}: first row is numeric; an object file starts with one header row (x,y,z)")
    except ValueError:
        pass
    ncol = len(rows[0])
    if ncol not in (3, 4):
        raise CalibrationError(f"{path}: the header must name 3 columns x,y,z (+ a 4th: ball diameter mm), "
                               f"found {ncol}")
    pts = []
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != ncol:
            raise CalibrationError(f"{path} line {i}: expected {ncol} columns "
                                   f"{'x,y,z' if ncol == 3 else 'x,y,z,diameter'}, found {len(r)}")
        try:
            pts.append([float(c) for c in r])
        except ValueError as exc:
            raise CalibrationError(f"{path} line {i}: not a number ({exc})") from exc
    arr = np.array(pts, dtype=float).reshape(-1, ncol)
    xyz = validate_object_points(arr[:, :3], what=str(path))
    if ncol == 3:
        return xyz, None
    d = arr[:, 3]
    bad = np.flatnonzero(~(np.isfinite(d) & (d > 0)))
    if bad.size:
        raise CalibrationError(f"{path}: ball diameter of marker(s) {', '.join(str(i + 1) for i in bad)} "
                               "must be a positive number of mm")
    return xyz, d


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
        rows = [r for r in csv.reader(open(path, newline="", encoding="utf-8")) if any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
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
