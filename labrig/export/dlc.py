"""DeepLabCut-style export: one pandas table per camera, as DLC writes its predictions.

Columns are a 3-level MultiIndex (scorer, bodyparts, coords) with coords
x, y, likelihood; the index is the frame number. Files per camera:
``<trial>_<camera><scorer>.h5`` with key ``df_with_missing`` (PyTables) and
the same as ``.csv`` (3 header rows, as DLC's CSV): ``<video stem><scorer>``,
the name DLC's ``find_analyzed_data`` looks for beside the plain videos
``<trial>_<camera>.mp4`` of :mod:`labrig.export.video`.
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
from labrig.errors import ConfigError, TrackingError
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


def default_scorer(run: TrackingRun) -> str:
    """``DLC_labrig_<method>``: DLC scorer names start with DLC (its legacy lookup swaps DLC for DeepCut)."""
    return f"DLC_labrig_{run.method}"


def table_stem(video_stem: str, scorer: str) -> str:
    """``<video stem><scorer>``: the name DLC's find_analyzed_data looks for beside a video."""
    return f"{video_stem}{scorer}"


def write_dlc(run: TrackingRun, out_dir: str | Path, *, scorer: str | None = None, trial_stem: str = "",
              hdf5: bool = True, source: str = "") -> list[Path]:
    """Write one DLC table per camera as ``<video stem><scorer>.h5`` (and .csv).

    The video stem is ``<trial_stem>_<camera>`` (the plain videos of
    :mod:`labrig.export.video`; just ``<camera>`` without a trial stem), so
    DLC's own lookup (``<video stem><scorer>.h5`` beside the video) finds the
    tables. HDF5 (key ``df_with_missing``, as DLC writes it) needs PyTables,
    a labrig dependency; without it a clear error says what to install, and
    ``hdf5=False`` writes the CSVs only.
    """
    out = Path(out_dir)
    scorer = scorer or default_scorer(run)
    if hdf5 and not have_pytables():
        raise ConfigError("DeepLabCut .h5 tables need PyTables: pip install tables "
                          "(a labrig dependency; it is missing from this environment)")
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for c, name in enumerate(camera_names(run)):
        df = dlc_table(run, c, scorer)
        stem = table_stem(f"{trial_stem}_{name}" if trial_stem else name, scorer)
        p = out / f"{stem}.csv"
        df.to_csv(p)
        paths.append(p)
        if hdf5:
            h = out / f"{stem}.h5"
            df.to_hdf(h, key=HDF_KEY, mode="w", format="table")
            paths.append(h)
    video = f"{trial_stem}_<camera>" if trial_stem else "<camera>"
    readme = out / "README_dlc.txt"
    readme.write_text(
        "labrig -> DeepLabCut tables\n===========================\n"
        f"one table per camera: {video}{scorer}.h5 (key {HDF_KEY}) and .csv (3 header rows:\n"
        "scorer, bodyparts, coords), named as DLC's lookup finds them beside the video\n"
        f"{video}.mp4 (labrig export --format video into the same folder)\n"
        + ("" if hdf5 else "HDF5 not written (CSV only was asked for).\n")
        + "index: frame (0-based, = trigger pulse = video frame); x, y: pixels, 0-based, upper-left origin\n"
        "likelihood is a fixed confidence per tracking status, not a network output:\n"
        + "".join(f"  {k}: {v}\n" for k, v in LIKELIHOOD.items())
        + "  (0 and NaN x, y where there is no position)\n"
        + (f"source: {source}\n" if source else ""))
    return paths + [readme]
