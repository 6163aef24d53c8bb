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

import datetime as _dt
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from labrig import __version__
from labrig.errors import DiskSpaceError, TrialFileError
# The layout's shared pieces and the reader live in two sibling modules (this
# one would be 650 lines otherwise); labrig.store.trial stays the one import path.
from labrig.store.layout import (_PER_FRAME, PARTIAL_SUFFIX, RGB_CHUNK, SCHEMA, SCHEMA_VERSION,  # noqa: F401
                                 CameraSpec, TrialMeta, _json, _partial, _write_calibration, check_free_space,
                                 estimate_trial_bytes, safe_name, trial_path)
from labrig.store.reader import (TrialReader, _open, attach_calibration, list_tracking_runs,  # noqa: F401
                               open_trial, read_tracking_run, validate, write_tracking_run)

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

