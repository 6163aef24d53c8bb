"""THE trial-file layout: one HDF5 file per trial, versioned, self-describing.

Everything that writes or reads a trial goes through this module.

Layout (schema ``labrig-trial`` version 1)::

    /                         attrs: schema, schema_version, labrig_version, trial_id,
                                     subject, session, trial, rig, operator, note,
                                     start_time, end_time, n_frames, rate_hz, complete,
                                     incomplete_reason, image_origin, pixel_base
    /config                   attrs: rig_config_json (snapshot of rig.toml as JSON)
    /cameras/<name>           attrs: index, width, height, bayer, side, serial
        rgb       (F,H,W,3) u8  debayered frames, chunked (1,100,256,3) tiles
        raw       (F,H,W)   u8  optional raw Bayer mosaic, contiguous
        missing   (F,)      u8  1 = no frame for this pulse (an explicit gap)
        pulse     (F,)      i64 trigger pulse number of row f (row f is pulse f)
        frame_counter (F,)  i64 camera acquisition counter (-1 = none)
        camera_timestamp (F,) f64 s, camera clock (NaN = none)
        host_time (F,)      f64 s, host receive time, time.time() base (NaN = none)
    /triggerbox               attrs: settings; clock_samples (K,4) [send_t, count, frac, recv_t]
                              attrs clock_fit_json
    /calibration              attrs calibration_json; coefs (C,11) (upper-left, 0-based)
    /summary                  attrs summary_json
    /tracking/<run_nnn>       tracking runs (several coexist; never overwritten)

Rows are indexed by pulse number, so a dropped frame is a row flagged
missing, never a shift of later frames.

Nothing lost: the writer creates ``<name>.partial`` with every dataset
allocated up front and all HDF5 metadata flushed, then closes the HDF5
handle and writes frame bytes with ``os.pwrite`` at the datasets' file
offsets. Frame writes therefore never change HDF5 metadata, and a writer
killed with SIGKILL leaves a valid file whose written frames are readable
(``complete`` stays false). ``close`` reopens the file, writes the final
attributes, and links it to its final name without ever replacing a file.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import json
import os
import re
import shutil
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from labrig import __version__
from labrig.errors import ConfigError, DiskSpaceError, TrialFileError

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


# ---------------------------------------------------------------- writer
class TrialWriter:
    """Write one trial. Create with :meth:`create`; always :meth:`close` (or use ``with``)."""

    def __init__(self, path: Path, partial: Path, cameras: list[CameraSpec], n_frames: int,
                 offsets: dict, rgb_tiles: dict):
        self.path, self.partial, self.cameras, self.n_frames = path, partial, cameras, n_frames
        self._offsets = offsets          # (cam, dataset) -> byte offset of a contiguous dataset
        self._rgb_tiles = rgb_tiles      # cam -> (chunk offsets (F, T), tile origins, tile shape)
        self._fd = os.open(partial, os.O_RDWR)
        self._attrs: dict[str, Any] = {}
        self._groups: dict[str, dict] = {}
        self._clock = None
        self.frames_written = np.zeros(len(cameras), dtype=np.int64)
        self.bytes_written = 0
        self.closed = False

    # ---- creation
    @classmethod
    def create(cls, path: str | Path, *, cameras: list[CameraSpec], n_frames: int, rate_hz: float,
               meta: TrialMeta, store_rgb: bool = True, store_raw: bool = False,
               rig_config: dict | None = None, calibration=None, check_disk: bool = True) -> "TrialWriter":
        path = Path(path)
        partial = _partial(path)
        if n_frames <= 0:
            raise TrialFileError(f"a trial needs at least one frame (got n_frames={n_frames})")
        if not (isinstance(rate_hz, (int, float, np.integer, np.floating)) and np.isfinite(rate_hz)
                and rate_hz > 0):
            raise TrialFileError(f"the frame rate must be a positive number of Hz (got rate_hz={rate_hz!r})")
        if not cameras:
            raise TrialFileError("a trial needs at least one camera")
        if not (store_rgb or store_raw):
            raise TrialFileError("nothing to store: store_rgb and store_raw are both off")
        names = [c.name for c in cameras]
        if len(set(names)) != len(names):
            raise TrialFileError(f"duplicate camera names {names}")
        for c in cameras:
            safe_name(c.name, "camera name")
        for p in (path, partial):
            if p.exists():
                raise TrialFileError(f"{p} already exists: labrig never overwrites a trial")
        path.parent.mkdir(parents=True, exist_ok=True)
        if check_disk:
            check_free_space(path.parent, estimate_trial_bytes(cameras, n_frames, store_rgb, store_raw))
        offsets, tiles = {}, {}
        try:
            with h5py.File(partial, "x", libver=("v110", "latest")) as f:
                a = f.attrs
                a.update({"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "labrig_version": __version__,
                          "trial_id": meta.trial_id, "subject": meta.subject, "session": meta.session,
                          "trial": meta.trial, "rig": meta.rig, "operator": meta.operator, "note": meta.note,
                          "start_time": meta.start_time, "end_time": "", "n_frames": int(n_frames),
                          "rate_hz": float(rate_hz), "rate_units": "Hz", "complete": False,
                          "incomplete_reason": "writer did not finish (still recording, killed or crashed)",
                          "image_origin": "upper-left", "pixel_base": 0,
                          "coordinates": "x right, y down, 0-based pixel centres"})
                f.create_group("config").attrs["rig_config_json"] = _json(rig_config or {})
                f.create_group("triggerbox")
                f.create_group("summary").attrs["summary_json"] = "{}"
                f.create_group("tracking")
                cams = f.create_group("cameras")
                for i, c in enumerate(cameras):
                    g = cams.create_group(c.name)
                    g.attrs.update({"index": i, "width": c.width, "height": c.height,
                                    "bayer": c.bayer or "", "side": c.side, "serial": c.serial})
                    for name, (dt, fill, units) in _PER_FRAME.items():
                        d = _contiguous(g, name, (n_frames,), dt)
                        d[...] = fill
                        d.attrs["units"] = units
                        offsets[(i, name)] = d.id.get_offset()
                    if store_raw:
                        d = _contiguous(g, "raw", (n_frames, c.height, c.width), np.uint8)
                        d.attrs.update({"units": "DN", "bayer_pattern": c.bayer or "",
                                        "description": "raw sensor mosaic"})
                        offsets[(i, "raw")] = d.id.get_offset()
                    if store_rgb:
                        d = _chunked(g, "rgb", (n_frames, c.height, c.width, 3), RGB_CHUNK)
                        d.attrs.update({"units": "DN", "channel_order": "RGB",
                                        "description": "debayered frames"})
                        tiles[i] = _tile_table(d, n_frames, c.height, c.width)
                if calibration is not None:
                    _write_calibration(f, calibration)
                f.flush()
        except TrialFileError:
            raise
        except OSError as exc:
            partial.unlink(missing_ok=True)
            raise TrialFileError(f"cannot create trial file {partial}: {exc}") from exc
        w = cls(path, partial, list(cameras), n_frames, offsets, tiles)
        w.rate_hz = float(rate_hz)
        return w

    # ---- frames
    def _pwrite(self, data, offset: int) -> None:
        try:
            n = os.pwrite(self._fd, data, offset)
        except OSError as exc:
            if exc.errno == 28:  # ENOSPC
                raise DiskSpaceError(f"disk full while writing {self.partial}") from exc
            raise TrialFileError(f"write to {self.partial} failed: {exc}") from exc
        if n != len(memoryview(data).cast("B")):
            raise DiskSpaceError(f"short write to {self.partial} (disk full?)")
        self.bytes_written += n

    def _check(self, cam: int, frame: int) -> CameraSpec:
        if self.closed:
            raise TrialFileError("trial writer is closed")
        if not 0 <= cam < len(self.cameras):
            raise TrialFileError(f"no camera index {cam}")
        if not 0 <= frame < self.n_frames:
            raise TrialFileError(f"frame {frame} outside 0..{self.n_frames - 1}")
        return self.cameras[cam]

    def write_frame(self, cam: int, frame: int, *, rgb=None, raw=None, counter: int = -1,
                    cam_timestamp: float = float("nan"), host_time: float = float("nan"),
                    pulse: int | None = None) -> None:
        """Store one frame and its metadata at row *frame* (= its pulse number)."""
        c = self._check(cam, frame)
        if raw is not None:
            if (cam, "raw") not in self._offsets:
                raise TrialFileError("this trial file was created without raw frames")
            raw = np.ascontiguousarray(raw, dtype=np.uint8)
            if raw.shape != (c.height, c.width):
                raise TrialFileError(f"raw frame shape {raw.shape} != {(c.height, c.width)} for {c.name}")
            self._pwrite(raw, self._offsets[(cam, "raw")] + frame * raw.nbytes)
        if rgb is not None:
            if cam not in self._rgb_tiles:
                raise TrialFileError("this trial file was created without RGB frames")
            rgb = np.asarray(rgb, dtype=np.uint8)
            if rgb.shape != (c.height, c.width, 3):
                raise TrialFileError(f"RGB frame shape {rgb.shape} != {(c.height, c.width, 3)} for {c.name}")
            offsets, origins, (th, tw) = self._rgb_tiles[cam]
            for off, (y, x) in zip(offsets[frame], origins):
                tile = rgb[y:y + th, x:x + tw]
                if tile.shape[:2] != (th, tw):   # edge tile: HDF5 stores full chunks
                    pad = np.zeros((th, tw, 3), np.uint8)
                    pad[:tile.shape[0], :tile.shape[1]] = tile
                    tile = pad
                self._pwrite(np.ascontiguousarray(tile), int(off))
        if raw is None and rgb is None:
            raise TrialFileError("write_frame needs rgb and/or raw")
        self._meta(cam, frame, 0, -1 if pulse is None else pulse, counter, cam_timestamp, host_time)
        self.frames_written[cam] += 1

    def mark_missing(self, cam: int, frame: int, pulse: int | None = None) -> None:
        """Record explicitly that no frame arrived for this pulse."""
        self._check(cam, frame)
        self._meta(cam, frame, 1, frame if pulse is None else pulse, -1, float("nan"), float("nan"))

    def _meta(self, cam, frame, missing, pulse, counter, cam_ts, host_t) -> None:
        # Write the flag last: a frame counts as present only once its pixels are down.
        o = self._offsets
        self._pwrite(np.int64(pulse if pulse >= 0 else frame).tobytes(), o[(cam, "pulse")] + 8 * frame)
        self._pwrite(np.int64(counter).tobytes(), o[(cam, "frame_counter")] + 8 * frame)
        self._pwrite(np.float64(cam_ts).tobytes(), o[(cam, "camera_timestamp")] + 8 * frame)
        self._pwrite(np.float64(host_t).tobytes(), o[(cam, "host_time")] + 8 * frame)
        self._pwrite(bytes([missing]), o[(cam, "missing")] + frame)

    # ---- trial-level records (written at close)
    def set_triggerbox(self, settings: dict) -> None:
        self._groups.setdefault("triggerbox", {})["settings_json"] = _json(settings)

    def set_clock(self, samples, fit: dict) -> None:
        self._clock = (np.asarray(samples, dtype=np.float64).reshape(-1, 4), fit)

    def set_summary(self, summary: dict) -> None:
        self._groups.setdefault("summary", {})["summary_json"] = _json(summary)

    def flush(self) -> None:
        """Push written frames to the OS (they survive a killed process from here on)."""
        os.fsync(self._fd)

    def close(self, complete: bool = True, reason: str = "") -> Path:
        """Finish the file and rename it to its final name; returns that path."""
        if self.closed:
            return self.path
        self.closed = True
        try:
            os.fsync(self._fd)
        except OSError:
            pass
        os.close(self._fd)
        try:
            with h5py.File(self.partial, "r+") as f:
                for g, attrs in self._groups.items():
                    f[g].attrs.update(attrs)
                if self._clock is not None:
                    s, fit = self._clock
                    d = f["triggerbox"].create_dataset("clock_samples", data=s)
                    d.attrs["columns"] = "send_time_s,pulse_count,fraction,recv_time_s"
                    f["triggerbox"].attrs["clock_fit_json"] = _json(fit)
                f.attrs["end_time"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")
                f.attrs["complete"] = bool(complete)
                f.attrs["incomplete_reason"] = "" if complete else (reason or "incomplete")
        except OSError as exc:
            raise TrialFileError(
                f"could not finalise {self.partial} (its frames are still in it): {exc}") from exc
        try:
            os.link(self.partial, self.path)   # fails if the final name exists: never overwrite
        except FileExistsError as exc:
            raise TrialFileError(f"{self.path} appeared meanwhile; trial kept as {self.partial}") from exc
        os.unlink(self.partial)
        return self.path

    def __enter__(self):
        return self

    def __exit__(self, et, ev, tb):
        if not self.closed:
            self.close(complete=et is None, reason="" if et is None else f"{et.__name__}: {ev}")


def _contiguous(g, name, shape, dtype):
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_layout(h5py.h5d.CONTIGUOUS)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    dcpl.set_fill_time(h5py.h5d.FILL_TIME_NEVER)
    sid = h5py.h5s.create_simple(shape)
    tid = h5py.h5t.py_create(np.dtype(dtype))
    return h5py.Dataset(h5py.h5d.create(g.id, name.encode(), tid, sid, dcpl=dcpl))


def _chunked(g, name, shape, chunk):
    chunk = tuple(min(c, s) for c, s in zip(chunk, shape))
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_chunk(chunk)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    dcpl.set_fill_time(h5py.h5d.FILL_TIME_NEVER)
    sid = h5py.h5s.create_simple(shape)
    return h5py.Dataset(h5py.h5d.create(g.id, name.encode(), h5py.h5t.STD_U8LE, sid, dcpl=dcpl))


def _tile_table(d, n_frames, h, w):
    """File offsets of every RGB chunk: (offsets (F, T) int64, [(y, x)] tile origins, (th, tw)).

    HDF5 allocates early chunks in index order, so offsets are normally linear in
    the frame; that is verified on a sample and exact lookups are used otherwise.
    """
    _, th, tw, _ = d.chunks
    ids = d.id
    origins = [(y, x) for y in range(0, h, th) for x in range(0, w, tw)]

    def lookup(k):
        return np.array([ids.get_chunk_info_by_coord((k, y, x, 0)).byte_offset for y, x in origins],
                        dtype=np.int64)

    first = lookup(0)
    stride = (lookup(1)[0] - first[0]) if n_frames > 1 else 0
    offsets = first[None, :] + stride * np.arange(n_frames, dtype=np.int64)[:, None]
    probe = sorted(set(np.linspace(0, n_frames - 1, min(n_frames, 16)).astype(int)))
    if any(not np.array_equal(lookup(k), offsets[k]) for k in probe):
        offsets = np.stack([lookup(k) for k in range(n_frames)])
    return offsets, origins, (th, tw)


# ---------------------------------------------------------------- calibration & tracking groups
def _write_calibration(f: h5py.File, calibration) -> None:
    if "calibration" in f:
        del f["calibration"]
    g = f.create_group("calibration")
    g.attrs["calibration_json"] = calibration.to_json()
    d = g.create_dataset("coefs", data=np.asarray(calibration.coefs, dtype=np.float64))
    d.attrs.update({"layout": "(camera, L1..L11)", "image_origin": "upper-left", "pixel_base": 0,
                    "camera_names": ",".join(calibration.camera_names), "units": "mm -> px"})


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


def write_tracking_run(path: str | Path, run) -> str:
    """Store a TrackingRun as a new group tracking/run_NNN; returns its name."""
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
        g.attrs["latest"] = name
        return name


def read_tracking_run(path: str | Path, name: str | None = None):
    from labrig.tracks import TrackingRun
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


def _status_codes():
    from labrig.tracks import STATUS
    return STATUS


# ---------------------------------------------------------------- reader
def _open(path: str | Path, mode: str) -> h5py.File:
    path = Path(path)
    if not path.exists():
        raise TrialFileError(f"no such trial file: {path}")
    try:
        f = h5py.File(path, mode)
    except OSError as exc:
        raise TrialFileError(f"{path} is not a readable HDF5 file (corrupt or truncated?): {exc}") from exc
    if f.attrs.get("schema") != SCHEMA:
        f.close()
        raise TrialFileError(f"{path} is an HDF5 file but not a labrig trial (no schema={SCHEMA!r} attribute)")
    v = int(f.attrs.get("schema_version", -1))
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
        except (KeyError, ValueError) as exc:
            self._f.close()
            raise TrialFileError(f"{self.path}: trial file is damaged (missing {exc})") from exc
        self.partial = self.path.name.endswith(PARTIAL_SUFFIX)
        self.complete = bool(a.get("complete", False)) and not self.partial
        self.reason = "" if self.complete else str(a.get("incomplete_reason", "incomplete"))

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

    def _frame_ok(self, frame: int) -> None:
        if not 0 <= frame < self.n_frames:
            raise TrialFileError(f"frame {frame} outside 0..{self.n_frames - 1}")

    def has_rgb(self, cam=0) -> bool:
        return "rgb" in self._cam(cam)

    def has_raw(self, cam=0) -> bool:
        return "raw" in self._cam(cam)

    def rgb(self, cam, frame: int) -> np.ndarray:
        self._frame_ok(frame)
        g = self._cam(cam)
        if "rgb" not in g:
            from labrig.acquire.debayer import debayer  # raw-only trial: debayer on read
            return debayer(self.raw(cam, frame), str(g.attrs["bayer"]))
        return g["rgb"][frame]

    def crop(self, cam, frame: int, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
        self._frame_ok(frame)
        g = self._cam(cam)
        if "rgb" not in g:
            return self.rgb(cam, frame)[y0:y1, x0:x1]
        return g["rgb"][frame, y0:y1, x0:x1]

    def raw(self, cam, frame: int) -> np.ndarray:
        self._frame_ok(frame)
        g = self._cam(cam)
        if "raw" not in g:
            raise TrialFileError(f"{self.path}: raw frames were not stored for {g.name}")
        return g["raw"][frame]

    def missing(self, cam) -> np.ndarray:
        return self._cam(cam)["missing"][()].astype(bool)

    def pulses(self, cam) -> np.ndarray:
        return self._cam(cam)["pulse"][()]

    def counters(self, cam) -> np.ndarray:
        return self._cam(cam)["frame_counter"][()]

    def camera_timestamps(self, cam) -> np.ndarray:
        return self._cam(cam)["camera_timestamp"][()]

    def host_times(self, cam) -> np.ndarray:
        return self._cam(cam)["host_time"][()]

    @property
    def calibration(self):
        if "calibration" not in self._f:
            return None
        from labrig.calibrate.model import RigCalibration
        return RigCalibration.from_json(self._f["calibration"].attrs["calibration_json"])

    @property
    def summary(self) -> dict:
        return json.loads(self._f["summary"].attrs.get("summary_json", "{}"))

    @property
    def rig_config(self) -> dict:
        return json.loads(self._f["config"].attrs.get("rig_config_json", "{}"))

    @property
    def triggerbox_settings(self) -> dict:
        return json.loads(self._f["triggerbox"].attrs.get("settings_json", "{}"))

    @property
    def clock_fit(self) -> dict:
        return json.loads(self._f["triggerbox"].attrs.get("clock_fit_json", "{}"))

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


def open_trial(path: str | Path) -> TrialReader:
    return TrialReader(path)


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
