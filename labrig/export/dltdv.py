"""DLTdv8 export: xypts.csv, xyzpts.csv, xyzres.csv and the DLT coefficients.

DLTdv8 (Hedrick lab, MATLAB) digitises with an upper-left image origin but
numbers pixels from 1, so a labrig point (x, y) (0-based pixel centres) is
(x + 1, y + 1) there. The coefficients must follow, and they can exactly:
with D = L9 X + L10 Y + L11 Z + 1,

    u + 1 = (L1 X + L2 Y + L3 Z + L4) / D + D / D
          = ((L1 + L9) X + (L2 + L10) Y + (L3 + L11) Z + (L4 + 1)) / D

so L1..L3 += L9..L11, L4 += 1, and likewise L5..L7 += L9..L11, L8 += 1;
L9..L11 (the denominator) are unchanged. 3D points and DLT residuals do not
change. (The shift itself is labrig.calibrate.io.shift_pixels; this module
writes the files DLTdv8 loads.)

Lens distortion: DLTdv8's camera model is the plain 11-parameter DLT. When the
calibration has a lens model (RigCalibration.distortion) the coefficients
written are its DLT part, xypts.csv still holds the pixels of the videos (so
points sit on the paws in DLTdv8), and a second table
xypts_undistorted.csv holds the same points undistorted by the lens model:
those are the points DLTdv8's DLT reconstructs to xyzpts.csv. Reconstructing
xypts.csv itself in DLTdv8 is off by the lens bending; the README written with
the files and a logged warning say so, with the largest shift in pixels.

Points: pt1..pt4 = labrig.conventions.PAWS = front_right, hind_right,
front_left, hind_left. One row per frame (row 1 = labrig frame 0), NaN where
a camera has no position for a paw.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from labrig.calibrate.io import shift_pixels, write_dlt_csv
from labrig.conventions import PAWS
from labrig.errors import TrackingError
from labrig.export.tidy import camera_names
from labrig.geometry.lens import undistort_cameras
from labrig.store.tracks import STATUS, TrackingRun

logger = logging.getLogger(__name__)

PIXEL_BASE = 1          # DLTdv8 / MATLAB
ORIGIN = "upper-left"   # DLTdv8's default


def xypts_header(n_cameras: int, n_points: int = len(PAWS)) -> list[str]:
    return [f"pt{i + 1}_cam{j + 1}_{a}" for i in range(n_points) for j in range(n_cameras) for a in "XY"]


def xypts_array(run: TrackingRun, statuses: tuple[str, ...] | None = None, lens=None) -> np.ndarray:
    """(F, P*C*2) DLTdv8 xypts values (1-based pixels, NaN = missing).

    ``statuses``: keep only cells with these status names (None = every cell
    that has a position). ``lens``: a LensDLT (RigCalibration.lens_coefs) whose
    lens model undistorts the points first (None: the pixels as tracked).
    """
    xy = run.xy.astype(np.float64)                            # (F, C, P, 2)
    if lens is not None:
        xy = undistort_cameras(lens, xy.transpose(0, 2, 1, 3)).transpose(0, 2, 1, 3)
    xy = xy + PIXEL_BASE
    if statuses is not None:
        unknown = set(statuses) - set(STATUS)
        if unknown:
            raise TrackingError(f"unknown status names {sorted(unknown)}; expected some of {', '.join(STATUS)}")
        keep = np.isin(run.status, [STATUS[s] for s in statuses])
        xy = np.where(keep[..., None], xy, np.nan)
    F, C, P, _ = xy.shape
    return xy.transpose(0, 2, 1, 3).reshape(F, P * C * 2)     # pt-major, then camera, then X/Y


def xyzpts_array(run: TrackingRun) -> np.ndarray:
    F, P, _ = run.xyz.shape
    return run.xyz.astype(np.float64).reshape(F, P * 3)


def dltdv_coefs(coefs: np.ndarray) -> np.ndarray:
    """labrig (C, 11) coefficients -> DLTdv8's (C, 11): upper-left origin, 1-based pixels."""
    return shift_pixels(np.asarray(coefs, dtype=float), PIXEL_BASE, PIXEL_BASE)


def _write_table(path: Path, header: list[str], values: np.ndarray, fmt: str) -> None:
    with open(path, "w", newline="") as fh:
        fh.write(",".join(header) + "\n")
        for row in values:
            fh.write(",".join("NaN" if not np.isfinite(v) else fmt % v for v in row) + "\n")


def readme_text(run: TrackingRun, cams: list[str], have_coefs: bool, prefix: str, source: str,
                lens_shift_px: float | None = None) -> str:
    lines = [
        "labrig -> DLTdv8 export",
        "=======================",
        f"{prefix}xypts.csv   2D points, columns pt{{i}}_cam{{j}}_X, pt{{i}}_cam{{j}}_Y, one row per frame",
        f"{prefix}xyzpts.csv  3D points, columns pt{{i}}_X, pt{{i}}_Y, pt{{i}}_Z (mm, the calibration's world frame)",
        f"{prefix}xyzres.csv  DLT residual per point, column pt{{i}}_dltres (px): sqrt(SSE / (2n - 3)), n cameras used",
    ]
    if have_coefs:
        lines.append(f"{prefix}DLTcoefs.csv 11 rows (L1..L11) x {len(cams)} camera columns, no header")
    else:
        lines.append("(no DLT coefficients: the trial file has no calibration)")
    lines += [
        "",
        "Conventions (DLTdv8's):",
        "  image origin upper-left, u right, v down; pixels numbered from 1 (MATLAB):",
        "  u = x + 1, v = y + 1 where x, y are labrig's 0-based pixel centres.",
        "  The coefficients are converted consistently (exact): L1..L3 += L9..L11, L4 += 1,",
        "  L5..L7 += L9..L11, L8 += 1; L9..L11 unchanged. Reconstructing xypts with these",
        "  coefficients gives the 3D points labrig's 0-based points give with its own.",
        "  Row r (1-based) = labrig frame r - 1 = trigger pulse r - 1. NaN = no position.",
        "Points:",
    ]
    if lens_shift_px is not None:
        lines[-1:-1] = [f"Lens distortion: the calibration has a lens model and DLTdv8 has none. {prefix}DLTcoefs.csv",
                  "  is its DLT part; xypts.csv holds the pixels in the videos (up to "
                  f"{lens_shift_px:.2f} px from the undistorted ones);",
                  f"  {prefix}xypts_undistorted.csv holds the same points undistorted by the lens model: those",
                  "  reconstruct in DLTdv8 to xyzpts.csv. xypts.csv reconstructed with DLTcoefs.csv is off by",
                  "  the lens bending (labrig's own xyzpts.csv are through the lens model)."]
    lines += [f"  pt{i + 1} = {p}" for i, p in enumerate(PAWS)]
    lines.append("Cameras:")
    lines += [f"  cam{j + 1} = {n}" for j, n in enumerate(cams)]
    lines += ["", f"tracking method: {run.method}; labrig {run.labrig_version or '?'}; created {run.created}"]
    if source:
        lines.append(f"source: {source}")
    return "\n".join(lines) + "\n"


def write_dltdv(run: TrackingRun, out_dir: str | Path, *, calibration=None, prefix: str = "",
                statuses: tuple[str, ...] | None = None, source: str = "") -> list[Path]:
    """Write the DLTdv8 files (and DLTcoefs.csv when *calibration* is given) into *out_dir*."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cams = camera_names(run)
    F, C = run.n_frames, run.n_cameras
    P = len(PAWS)
    paths = [out / f"{prefix}xypts.csv", out / f"{prefix}xyzpts.csv", out / f"{prefix}xyzres.csv"]
    _write_table(paths[0], xypts_header(C), xypts_array(run, statuses), "%.6f")
    _write_table(paths[1], [f"pt{i + 1}_{a}" for i in range(P) for a in "XYZ"], xyzpts_array(run), "%.6f")
    _write_table(paths[2], [f"pt{i + 1}_dltres" for i in range(P)],
                 run.residual.astype(np.float64).reshape(F, P), "%.6f")
    shift = None
    if calibration is not None:
        coefs = np.asarray(calibration.coefs, dtype=float)
        if coefs.shape[0] != C:
            raise TrackingError(f"calibration has {coefs.shape[0]} cameras, the tracking run {C}")
        p = write_dlt_csv(out / f"{prefix}DLTcoefs.csv", coefs, ORIGIN, calibration.image_size[1],
                          pixel_base=PIXEL_BASE, camera_names=cams)
        paths += [p, p.with_name(p.name + ".convention.json")]
        if getattr(calibration, "distortion", None) is not None:
            und = xypts_array(run, statuses, lens=calibration.lens_coefs)
            d = np.abs(und - xypts_array(run, statuses))
            shift = float(np.nanmax(d)) if np.isfinite(d).any() else 0.0
            paths.append(out / f"{prefix}xypts_undistorted.csv")
            _write_table(paths[-1], xypts_header(C), und, "%.6f")
            logger.warning("DLTdv8 has no lens model: %sDLTcoefs.csv is the calibration's DLT part; reconstruct "
                           "%sxypts_undistorted.csv (not xypts.csv, up to %.2f px off) in DLTdv8 to get xyzpts.csv",
                           prefix, prefix, shift)
    readme = out / "README.txt"
    readme.write_text(readme_text(run, cams, calibration is not None, prefix, source, shift))
    return paths + [readme]
