"""Reading trial files: TrialReader / open_trial, validate, and the tracking-run
and calibration groups of an existing trial (part of labrig.store.trial; import from there).

A foreign or corrupt file raises TrialFileError with a message naming the
problem, never an h5py traceback.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import h5py
import numpy as np

from labrig.bayer import debayer
from labrig.errors import CalibrationError, TrialFileError
from labrig.geometry.calibration import RigCalibration
from labrig.store.layout import (
    _PER_FRAME,
    PARTIAL_SUFFIX,
    SCHEMA,
    SCHEMA_VERSION,
    CameraSpec,
    TrialMeta,
    _json,
    _write_calibration,
)
from labrig.store.tracks import STATUS, TrackingRun


def attach_calibration(path: str | Path, calibration) -> None:
    """Attach or replace the calibration of an existing trial file."""
    with open_trial(path) as r:
        cameras = list(r.cameras)
    n = len(cameras)
    if len(calibration.camera_names) != n:
        raise TrialFileError(f"calibration has {len(calibration.camera_names)} cameras, trial has {n}")
    size = tuple(int(v) for v in calibration.image_size)
    wrong = [f"{c.name} {c.width}x{c.height}" for c in cameras if (c.width, c.height) != size]
    if wrong:   # DLT coefficients are in the calibration images' pixels: another size is another frame
        raise TrialFileError(f"calibration was made at {size[0]}x{size[1]} px but the trial's frames are "
                             f"{', '.join(wrong)}: it cannot be attached to {path}")
    with _open(path, "r+") as f:
        _write_calibration(f, calibration)


def list_tracking_runs(path: str | Path) -> list[str]:
    with _open(path, "r") as f:
        return sorted(f["tracking"].keys()) if "tracking" in f else []


_RUN_ARRAYS = ("xy", "status", "score", "xyz", "residual", "reproj")


def write_tracking_run(path: str | Path, run, provenance: dict | None = None) -> str:
    """Store a TrackingRun as a new group tracking/run_NNN; returns its name.

    provenance: who made the run, where and when (the lab worker's record), stored
    in the same write as attribute ``provenance_json``; see read_run_provenance."""
    with _open(path, "r+") as f:
        g = f.require_group("tracking")
        nums = [int(k[4:]) for k in g.keys() if k.startswith("run_") and k[4:].isdigit()]
        name = f"run_{(max(nums) + 1 if nums else 1):03d}"
        rg = g.create_group(name)
        for a in _RUN_ARRAYS:
            rg.create_dataset(a, data=np.asarray(getattr(run, a)), chunks=True, compression="gzip",
                              compression_opts=1)
        rg["xy"].attrs["layout"] = "(frame, camera, paw, [x, y]) px, upper-left origin, 0-based"
        rg["xyz"].attrs["layout"] = "(frame, paw, [X, Y, Z]) mm"
        rg["status"].attrs["codes_json"] = _json(_status_codes())
        meta = {k: getattr(run, k) for k in ("method", "params", "camera_names", "runtime_s",
                                             "labrig_version", "created", "parent", "note", "events")}
        rg.attrs["run_json"] = _json(meta)
        rg.attrs["method"] = run.method
        if provenance:
            rg.attrs["provenance_json"] = _json(provenance)
        g.attrs["latest"] = name
        return name


def read_tracking_run(path: str | Path, name: str | None = None):
    with _open(path, "r") as f:
        g = f.get("tracking")
        if g is None or not len(g):
            raise TrialFileError(f"{path} has no tracking runs")
        name = name or g.attrs.get("latest") or sorted(g.keys())[-1]
        if name not in g:
            raise TrialFileError(f"{path} has no tracking run {name!r} (has {', '.join(sorted(g))})")
        rg = g[name]
        arrays = {a: rg[a][()] for a in _RUN_ARRAYS}
        meta = json.loads(rg.attrs["run_json"])
    return TrackingRun(**arrays, **meta)


def read_run_provenance(path: str | Path, name: str) -> dict:
    """The provenance stored with run *name* ({} for a run stored without one)."""
    with _open(path, "r") as f:
        rg = f.get(f"tracking/{name}")
        if rg is None:
            raise TrialFileError(f"{path} has no tracking run {name!r}")
        text = rg.attrs.get("provenance_json", "")
    return json.loads(text) if text else {}


def _status_codes():
    return STATUS


# ---------------------------------------------------------------- reader
IN_PROCESS_WAIT_S = 3.0
"""How long a write waits for this process's own readers of the trial to close it (a list or summary
being read in a UI thread takes well under a second)."""


def _h5_open(path: Path, mode: str) -> h5py.File:
    """h5py.File, waiting up to IN_PROCESS_WAIT_S while this process's own readers hold the file
    (HDF5 refuses to open for writing a file the process has open read-only)."""
    deadline = time.monotonic() + IN_PROCESS_WAIT_S
    while True:
        try:
            return h5py.File(path, mode)
        except OSError as exc:
            if "already open for read-only" not in str(exc) or time.monotonic() > deadline:
                raise
        time.sleep(0.05)


def _open(path: str | Path, mode: str) -> h5py.File:
    path = Path(path)
    if not path.exists():
        raise TrialFileError(f"no such trial file: {path}")
    try:
        f = _h5_open(path, mode)
    except OSError as exc:
        if "already open for read-only" in str(exc):
            raise TrialFileError(f"{path} is open for reading elsewhere in this labrig process (e.g. a list "
                                 f"or a screen showing it) and stayed open for {IN_PROCESS_WAIT_S:.0f} s; "
                                 "close that view and try again") from exc
        if "lock" in str(exc).lower():
            raise TrialFileError(f"{path} is in use by another labrig process (it holds the file lock); "
                                 "wait for it to finish") from exc
        raise TrialFileError(f"{path} is not a readable HDF5 file (corrupt or truncated?): {exc}") from exc
    try:
        schema = f.attrs.get("schema")
        v = int(f.attrs.get("schema_version", -1))
    except (OSError, ValueError, TypeError, KeyError) as exc:
        f.close()
        raise TrialFileError(f"{path}: trial file is damaged (its attributes cannot be read: {exc})") from exc
    if schema != SCHEMA:
        f.close()
        raise TrialFileError(f"{path} is an HDF5 file but not a labrig trial (no schema={SCHEMA!r} attribute)")
    if v > SCHEMA_VERSION:
        f.close()
        raise TrialFileError(f"{path} uses trial schema v{v}; this labrig reads up to v{SCHEMA_VERSION}")
    return f


class TrialReader:
    """Read access to a trial. Opens the HDF5 file read-only; use as a context manager or close()."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._f = _open(self.path, "r")
        a = self._f.attrs
        try:
            self.n_frames = int(a["n_frames"])
            self.rate_hz = float(a["rate_hz"])
            self.meta = TrialMeta(subject=str(a["subject"]), session=str(a["session"]), trial=str(a["trial"]),
                                  rig=str(a["rig"]), operator=str(a.get("operator", "")),
                                  note=str(a.get("note", "")), start_time=str(a["start_time"]))
            groups = self._f["cameras"]
            order = sorted(groups.keys(), key=lambda k: int(groups[k].attrs["index"]))
            self.cameras = [CameraSpec(name=k, width=int(groups[k].attrs["width"]),
                                       height=int(groups[k].attrs["height"]),
                                       bayer=str(groups[k].attrs["bayer"]) or None,
                                       side=str(groups[k].attrs["side"]), serial=str(groups[k].attrs["serial"]))
                            for k in order]
            self.partial = self.path.name.endswith(PARTIAL_SUFFIX)
            self.complete = bool(a.get("complete", False)) and not self.partial
            self.reason = "" if self.complete else str(a.get("incomplete_reason", "incomplete"))
            self._check_shapes()
        except (KeyError, ValueError, TypeError, OSError) as exc:
            self._f.close()
            raise TrialFileError(f"{self.path}: trial file is damaged (missing or unreadable {exc})") from exc
        except TrialFileError:
            self._f.close()
            raise
        self._rgb_saved: dict[str, np.ndarray] = {}

    def _check_shapes(self) -> None:
        """Every per-frame dataset and frame array must have n_frames rows (else frames would be invented)."""
        for c in self.cameras:
            g = self._f["cameras"][c.name]
            for name in (*_PER_FRAME, "rgb_saved", "rgb", "raw"):
                if name in g and g[name].shape[:1] != (self.n_frames,):
                    raise TrialFileError(f"{self.path}: trial file is damaged: n_frames is {self.n_frames} but "
                                         f"{c.name}/{name} has {g[name].shape[0]} rows")

    @property
    def camera_names(self) -> list[str]:
        return [c.name for c in self.cameras]

    def _cam(self, cam: int | str) -> h5py.Group:
        if isinstance(cam, str):
            if cam not in self._f["cameras"]:
                raise TrialFileError(f"trial has no camera {cam!r} (has {', '.join(self.camera_names)})")
            return self._f["cameras"][cam]
        if not 0 <= cam < len(self.cameras):
            raise TrialFileError(f"trial has no camera index {cam}")
        return self._f["cameras"][self.cameras[cam].name]

    def _read(self, cam, name: str, index=()):
        """dataset *name* of camera *cam*, indexed; a damaged file raises TrialFileError
        naming what is missing or unreadable (never an h5py KeyError / OSError)."""
        g = self._cam(cam)
        try:
            d = g[name]
        except KeyError:
            raise TrialFileError(f"{self.path}: trial file is damaged: camera {g.name.rsplit('/', 1)[-1]} "
                                 f"has no {name!r} dataset") from None
        try:
            return d[index]
        except (OSError, KeyError, ValueError) as exc:
            raise TrialFileError(f"{self.path}: cannot read {g.name}/{name} (damaged file?): {exc}") from exc

    def _frame_ok(self, frame: int) -> None:
        if not 0 <= frame < self.n_frames:
            raise TrialFileError(f"frame {frame} outside 0..{self.n_frames - 1}")

    def has_rgb(self, cam=0) -> bool:
        return "rgb" in self._cam(cam)

    def has_raw(self, cam=0) -> bool:
        return "raw" in self._cam(cam)

    def _rgb_row_saved(self, g, frame: int) -> bool:
        """False when the rgb row is not written yet (saving unfinished) but raw frames are there."""
        if "rgb" not in g:
            return False
        if "rgb_saved" not in g or "raw" not in g:
            return True
        saved = self._rgb_saved.get(g.name)
        if saved is None or not saved[frame]:
            saved = self._rgb_saved[g.name] = self._read(g.name.rsplit("/", 1)[-1], "rgb_saved").astype(bool)
        return bool(saved[frame])

    def rgb(self, cam, frame: int) -> np.ndarray:
        self._frame_ok(frame)
        g = self._cam(cam)
        if not self._rgb_row_saved(g, frame):
            bayer = str(g.attrs["bayer"])
            raw = self.raw(cam, frame)
            return debayer(raw, bayer) if bayer else np.repeat(raw[..., None], 3, axis=2)
        return self._read(cam, "rgb", frame)

    def crop(self, cam, frame: int, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
        self._frame_ok(frame)
        g = self._cam(cam)
        if not self._rgb_row_saved(g, frame):
            return self.rgb(cam, frame)[y0:y1, x0:x1]
        return self._read(cam, "rgb", (frame, slice(y0, y1), slice(x0, x1)))

    def rgb_pending(self, cam) -> int:
        """Frames present (not missing) whose RGB row is not saved yet (an unfinished save)."""
        g = self._cam(cam)
        if "rgb" not in g or "rgb_saved" not in g:
            return 0
        return int(((~self.missing(cam)) & ~self._read(cam, "rgb_saved").astype(bool)).sum())

    def raw(self, cam, frame: int) -> np.ndarray:
        self._frame_ok(frame)
        g = self._cam(cam)
        if "raw" not in g:
            raise TrialFileError(f"{self.path}: raw frames were not stored for {g.name}")
        return self._read(cam, "raw", frame)

    def missing(self, cam) -> np.ndarray:
        return self._read(cam, "missing").astype(bool)

    def pulses(self, cam) -> np.ndarray:
        return self._read(cam, "pulse")

    def counters(self, cam) -> np.ndarray:
        return self._read(cam, "frame_counter")

    def camera_timestamps(self, cam) -> np.ndarray:
        return self._read(cam, "camera_timestamp")

    def host_times(self, cam) -> np.ndarray:
        return self._read(cam, "host_time")

    @property
    def calibration(self):
        if "calibration" not in self._f:
            return None
        try:
            return RigCalibration.from_json(self._f["calibration"].attrs["calibration_json"])
        except (KeyError, ValueError, TypeError, CalibrationError) as exc:
            raise TrialFileError(f"{self.path}: the attached calibration is damaged: {exc}") from exc

    def _json_attr(self, group: str, name: str) -> dict:
        try:
            text = self._f[group].attrs.get(name, "{}") if group in self._f else "{}"
            out = json.loads(text)
        except (OSError, ValueError, TypeError, KeyError) as exc:
            raise TrialFileError(f"{self.path}: /{group} {name} is damaged: {exc}") from exc
        if not isinstance(out, dict):
            raise TrialFileError(f"{self.path}: /{group} {name} is damaged: not a JSON object")
        return out

    @property
    def summary(self) -> dict:
        return self._json_attr("summary", "summary_json")

    @property
    def rig_config(self) -> dict:
        return self._json_attr("config", "rig_config_json")

    @property
    def triggerbox_settings(self) -> dict:
        return self._json_attr("triggerbox", "settings_json")

    @property
    def clock_fit(self) -> dict:
        return self._json_attr("triggerbox", "clock_fit_json")

    @property
    def clock_samples(self) -> np.ndarray:
        tb = self._f["triggerbox"]
        return tb["clock_samples"][()] if "clock_samples" in tb else np.zeros((0, 4))

    def tracking_runs(self) -> list[str]:
        return sorted(self._f["tracking"].keys()) if "tracking" in self._f else []

    def close(self) -> None:
        self._f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def open_trial(path: str | os.PathLike[str]) -> TrialReader:
    return TrialReader(Path(path))


def validate(path: str | Path) -> list[str]:
    """Problems found in a trial file (empty list = valid)."""
    problems = []
    try:
        r = open_trial(path)
    except TrialFileError as exc:
        return [str(exc)]
    with r:
        f = r._f
        for g in ("config", "triggerbox", "summary", "tracking", "cameras"):
            if g not in f:
                problems.append(f"missing group /{g}")
        for c in r.cameras:
            g = f["cameras"][c.name]
            for name in _PER_FRAME:
                if name not in g:
                    problems.append(f"{c.name}: missing dataset {name}")
                elif g[name].shape != (r.n_frames,):
                    problems.append(f"{c.name}/{name}: shape {g[name].shape} != ({r.n_frames},)")
            if "rgb" not in g and "raw" not in g:
                problems.append(f"{c.name}: neither rgb nor raw frames")
            if "rgb" in g and g["rgb"].shape != (r.n_frames, c.height, c.width, 3):
                problems.append(f"{c.name}/rgb: shape {g['rgb'].shape}")
            if "raw" in g and g["raw"].shape != (r.n_frames, c.height, c.width):
                problems.append(f"{c.name}/raw: shape {g['raw'].shape}")
        if not r.complete:
            problems.append(f"incomplete: {r.reason}")
    return problems
