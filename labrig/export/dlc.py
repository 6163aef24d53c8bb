"""DeepLabCut-style export: one pandas table per camera, as DLC writes its predictions.

Columns are a 3-level MultiIndex (scorer, bodyparts, coords) with coords
x, y, likelihood; the index is the frame number. Files per camera:
``<camera>_<scorer>.csv`` (3 header rows, as DLC's CSV) and, when PyTables
is installed, ``<camera>_<scorer>.h5`` with key ``df_with_missing``.
Pixels: 0-based, upper-left origin, as DLC's.

labrig's fusion score is not a probability, so ``likelihood`` is a fixed
confidence per status (see LIKELIHOOD): measured positions 1.0, positions
that were inferred (spline prediction, remapped from the pair) 0.5, no
position 0.0 with x, y NaN. DLC's usual pcutoff of 0.6 thus keeps exactly the
positions measured in that camera.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pandas as pd

from labrig.conventions import PAWS
from labrig.errors import TrackingError
from labrig.export.tidy import camera_names
from labrig.store.tracks import STATUS, TrackingRun

LIKELIHOOD = {"detected": 1.0, "corrected": 1.0, "predicted": 0.5, "remapped": 0.5, "interpolated": 0.5,
              "lost": 0.0, "missing_frame": 0.0}
HDF_KEY = "df_with_missing"


def likelihood(status: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Per-cell likelihood from status codes; 0 where there is no position."""
    table = np.zeros(max(STATUS.values()) + 1)
    for name, code in STATUS.items():
        table[code] = LIKELIHOOD[name]
    out = table[status]
    return np.where(np.all(np.isfinite(xy), axis=-1), out, 0.0)


def dlc_table(run: TrackingRun, camera: int, scorer: str) -> pd.DataFrame:
    """The DLC-style DataFrame of one camera (index: frame; columns: scorer/bodyparts/coords)."""
    if not 0 <= camera < run.n_cameras:
        raise TrackingError(f"no camera index {camera} in a run of {run.n_cameras} cameras")
    xy = run.xy[:, camera].astype(np.float64)                       # (F, P, 2)
    lk = likelihood(run.status[:, camera], xy)                      # (F, P)
    values = np.concatenate([xy, lk[..., None]], axis=-1).reshape(run.n_frames, -1)
    cols = pd.MultiIndex.from_product([[scorer], list(PAWS), ["x", "y", "likelihood"]],
                                      names=["scorer", "bodyparts", "coords"])
    return pd.DataFrame(values, columns=cols, index=pd.RangeIndex(run.n_frames))


def read_dlc_csv(path: str | Path) -> pd.DataFrame:
    """Read a DLC-style CSV back (3 header rows, first column the frame index)."""
    return pd.read_csv(path, header=[0, 1, 2], index_col=0)


def have_pytables() -> bool:
    return importlib.util.find_spec("tables") is not None


def write_dlc(run: TrackingRun, out_dir: str | Path, *, scorer: str | None = None,
              hdf5: bool | None = None, source: str = "") -> list[Path]:
    """Write one DLC-style table per camera; HDF5 too when PyTables is available.

    ``hdf5=None`` writes HDF5 when possible; ``hdf5=True`` without PyTables
    raises a clear error; ``hdf5=False`` writes CSV only.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scorer = scorer or f"labrig_{run.method}"
    can_hdf = have_pytables()
    if hdf5 and not can_hdf:
        raise TrackingError("HDF5 DLC tables need PyTables: pip install tables (or export CSV only)")
    use_hdf = can_hdf if hdf5 is None else bool(hdf5)
    paths = []
    for c, name in enumerate(camera_names(run)):
        df = dlc_table(run, c, scorer)
        p = out / f"{name}_{scorer}.csv"
        df.to_csv(p)
        paths.append(p)
        if use_hdf:
            h = out / f"{name}_{scorer}.h5"
            df.to_hdf(h, key=HDF_KEY, mode="w", format="table")
            paths.append(h)
    note = ("HDF5 written (key df_with_missing)." if use_hdf else
            "HDF5 not written: PyTables is not installed (pip install tables); CSV only." if not can_hdf else
            "HDF5 not written (CSV only was asked for).")
    readme = out / "README.txt"
    readme.write_text(
        "labrig -> DeepLabCut-style tables\n=================================\n"
        f"one table per camera: <camera>_{scorer}.csv (3 header rows: scorer, bodyparts, coords)\n"
        f"{note}\n"
        "index: frame (0-based, = trigger pulse); x, y: pixels, 0-based, upper-left origin\n"
        "likelihood is a fixed confidence per tracking status, not a network output:\n"
        + "".join(f"  {k}: {v}\n" for k, v in LIKELIHOOD.items())
        + "  (0 and NaN x, y where there is no position)\n"
        + (f"source: {source}\n" if source else ""))
    return paths + [readme]
