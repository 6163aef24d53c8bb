"""Shared pieces of the trial-file layout (see labrig.store.trial for the layout itself).

Names, schema constants, the CameraSpec / TrialMeta records, user-name and
path rules, the free-disk check and the JSON encoding used by every
attribute. Split out of labrig.store.trial so the writer (labrig.store.trial) and the
reader (labrig.store.reader) share them without importing each other; import
everything from labrig.store.trial.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from labrig.errors import ConfigError, DiskSpaceError

SCHEMA = "labrig-trial"
SCHEMA_VERSION = 1
PARTIAL_SUFFIX = ".partial"
RGB_CHUNK = (1, 100, 256, 3)
_PER_FRAME = {  # name: (dtype, fill, units / meaning)
    "missing": (np.uint8, 1, "1 = no frame was received for this pulse"),
    "pulse": (np.int64, -1, "trigger pulse number (0 = first electrical pulse of the trial)"),
    "frame_counter": (np.int64, -1, "camera acquisition frame counter (acq_nframe); -1 = none"),
    "camera_timestamp": (np.float64, np.nan, "s, camera clock"),
    "host_time": (np.float64, np.nan, "s since the Unix epoch, host receive time"),
}
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_\-.]{0,63}$")


@dataclasses.dataclass
class CameraSpec:
    name: str
    width: int
    height: int
    bayer: str | None = "RGGB"
    side: str = "right"
    serial: str = ""


@dataclasses.dataclass
class TrialMeta:
    subject: str
    session: str
    trial: str
    rig: str
    operator: str = ""
    note: str = ""
    start_time: str = dataclasses.field(
        default_factory=lambda: _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds"))

    @property
    def trial_id(self) -> str:
        return f"{self.rig}/{self.subject}/{self.session}/{self.trial}"


# ---------------------------------------------------------------- paths, disk
def safe_name(value: str, what: str) -> str:
    """A user-typed name (subject, session, trial, rig) that cannot escape the data dir."""
    if not isinstance(value, str) or not _NAME_RE.match(value) or ".." in value:
        raise ConfigError(
            f"{what} {value!r} is not allowed: use 1-64 letters, digits, '_', '-' or '.', "
            "starting with a letter or digit (no '/', no '..')")
    return value


def trial_path(data_dir: str | Path, meta: TrialMeta) -> Path:
    """DATA/<subject>/<session>/<rig>-<trial>.h5 (the rig name keeps rigs apart in one store)."""
    for what in ("subject", "session", "trial", "rig"):
        safe_name(getattr(meta, what), what)
    root = Path(data_dir).resolve()
    path = (root / meta.subject / meta.session / f"{meta.rig}-{meta.trial}.h5").resolve()
    if root not in path.parents:
        raise ConfigError(f"trial path {path} escapes the data directory {root}")
    return path


def estimate_trial_bytes(cameras: list[CameraSpec], n_frames: int, store_rgb=True, store_raw=False) -> int:
    per = sum(c.width * c.height * (3 * store_rgb + store_raw) for c in cameras)
    return int(per * n_frames * 1.01) + (1 << 20)


def check_free_space(path: str | Path, needed: int, margin: float = 1.05) -> int:
    """Raise DiskSpaceError unless the disk holding *path* has room for *needed* bytes."""
    p = Path(path)
    while not p.exists():
        p = p.parent
    free = shutil.disk_usage(p).free
    if free < needed * margin:
        raise DiskSpaceError(
            f"not enough free disk space at {p}: trial needs ~{needed / 1e9:.2f} GB, "
            f"{free / 1e9:.2f} GB free")
    return free


def _partial(path: Path) -> Path:
    return path.with_name(path.name + PARTIAL_SUFFIX)


def _json(obj: Any) -> str:
    return json.dumps(obj, default=_json_default, allow_nan=True)


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")



def _write_calibration(f, calibration) -> None:
    """(Re)write the /calibration group of an open h5py.File."""
    if "calibration" in f:
        del f["calibration"]
    g = f.create_group("calibration")
    g.attrs["calibration_json"] = calibration.to_json()
    d = g.create_dataset("coefs", data=np.asarray(calibration.coefs, dtype=np.float64))
    d.attrs.update({"layout": "(camera, L1..L11)", "image_origin": "upper-left", "pixel_base": 0,
                    "camera_names": ",".join(calibration.camera_names), "units": "mm -> px"})

