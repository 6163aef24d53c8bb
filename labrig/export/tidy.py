"""Tidy CSV export: one row per observation, the format statistics software likes.

``tracks2d.csv``: frame, camera, paw, x, y, status, score - one row per
(frame, camera, paw), every cell of the run, so the status of lost or missing
cells is visible too (their x, y and score are empty).
``tracks3d.csv``: frame, paw, X, Y, Z, residual - one row per (frame, paw).

Pixels are labrig's (0-based, upper-left origin, y down); X, Y, Z in mm;
residual is the DLT residual in pixels. Empty fields mean "no value" (NaN).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from labrig.conventions import PAWS
from labrig.store.tracks import STATUS_NAMES, TrackingRun

COLUMNS_2D = ("frame", "camera", "paw", "x", "y", "status", "score")
COLUMNS_3D = ("frame", "paw", "X", "Y", "Z", "residual")


def camera_names(run: TrackingRun) -> list[str]:
    """The run's camera names, or cam1..camN when the run does not carry them."""
    return list(run.camera_names) or [f"cam{i + 1}" for i in range(run.n_cameras)]


def table_2d(run: TrackingRun) -> pd.DataFrame:
    """Long table of every (frame, camera, paw) cell, frame-major then camera then paw."""
    F, C, P = run.status.shape
    f, c, p = (a.ravel() for a in np.meshgrid(np.arange(F), np.arange(C), np.arange(P), indexing="ij"))
    status = np.array([STATUS_NAMES[int(s)] for s in range(max(STATUS_NAMES) + 1)], dtype=object)
    return pd.DataFrame({
        "frame": f,
        "camera": np.asarray(camera_names(run), dtype=object)[c],
        "paw": np.asarray(PAWS, dtype=object)[p],
        "x": run.xy[..., 0].ravel().astype(np.float64),
        "y": run.xy[..., 1].ravel().astype(np.float64),
        "status": status[run.status.ravel()],
        "score": run.score.ravel().astype(np.float64),
    }, columns=list(COLUMNS_2D))


def table_3d(run: TrackingRun) -> pd.DataFrame:
    """Long table of every (frame, paw): 3D position (mm) and DLT residual (px)."""
    F, P = run.residual.shape
    f, p = (a.ravel() for a in np.meshgrid(np.arange(F), np.arange(P), indexing="ij"))
    xyz = run.xyz.reshape(-1, 3).astype(np.float64)
    return pd.DataFrame({"frame": f, "paw": np.asarray(PAWS, dtype=object)[p],
                         "X": xyz[:, 0], "Y": xyz[:, 1], "Z": xyz[:, 2],
                         "residual": run.residual.ravel().astype(np.float64)},
                        columns=list(COLUMNS_3D))


README = """labrig tidy export
==================
tracks2d.csv  frame, camera, paw, x, y, status, score
              one row per frame, camera and paw (all cells, also lost ones)
tracks3d.csv  frame, paw, X, Y, Z, residual  (one row per frame and paw)

frame     0-based row of the trial (row f = trigger pulse f)
x, y      pixels, labrig convention: 0-based pixel centres, upper-left origin, y down
status    lost | detected | predicted (collision spline) | remapped (from the other
          camera of the pair / 3D) | interpolated (between two detections around a
          short gap) | corrected (given by the user) | missing_frame
score     fusion score of the chosen superpixel (lower = better)
X, Y, Z   mm in the calibration's world frame (X running direction, Z up)
residual  DLT residual sqrt(SSE / (2n - 3)) over the n cameras used, pixels
empty field = no value (NaN)
"""


def write_tidy(run: TrackingRun, out_dir: str | Path, *, source: str = "") -> list[Path]:
    """Write tracks2d.csv, tracks3d.csv and README.txt into *out_dir*; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    p2, p3, pr = out / "tracks2d.csv", out / "tracks3d.csv", out / "README.txt"
    table_2d(run).to_csv(p2, index=False, na_rep="", float_format="%.4f")
    table_3d(run).to_csv(p3, index=False, na_rep="", float_format="%.4f")
    pr.write_text(README + (f"\nsource: {source}\n" if source else ""))
    return [p2, p3, pr]
