"""THE trial-file layout: one HDF5 file per trial, versioned, self-describing.

Everything that writes or reads a trial goes through this module.

Layout (schema ``labrig-trial`` version 1)::

    /                         attrs: schema, schema_version, labrig_version, trial_id,
                                     subject, session, trial, rig, operator, note,
                                     start_time, end_time, n_frames, rate_hz, complete,
                                     incomplete_reason, image_origin, pixel_base
    /config                   attrs: rig_config_json (snapshot of rig.toml as JSON)
    /cameras/<name>           attrs: index, width, height, bayer, side, serial
        rgb       (F,H,W,3) u8  debayered frames, chunked in full-width bands of 16 rows
        rgb_saved (F,)      u8  1 = the rgb row is written (0: debayer it from raw)
        raw       (F,H,W)   u8  raw Bayer mosaic, contiguous (kept when attr keep_raw)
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

Nothing lost: the writer creates ``<name>.partial`` exclusively with every
dataset allocated up front (4 KiB aligned), its disk space reserved and all
HDF5 metadata flushed (labrig.store.create), then closes the HDF5 handle and
writes frame bytes with ``pwrite`` at the datasets' file offsets (O_DIRECT
for whole aligned frames). Frame writes never change HDF5 metadata, so a
writer killed with SIGKILL leaves a valid file whose written frames are
readable (``complete`` stays false; a row's ``missing`` flag is cleared only
after its pixels are down). The recorder writes raw frames during capture
(``write_raw``) and debayers them from the file into ``rgb`` afterwards
(``rgb_saved`` marks rows done; a reader debayers unsaved rows from raw).
``close`` reopens the file, drops the raw frames when they are not kept,
writes the final attributes and links it to its final name without ever
replacing a file; ``close(final=False)`` keeps a resumable ``.partial``.
"""
from __future__ import annotations

import datetime as _dt
import logging
import os
import threading
from pathlib import Path
from typing import Any

import numpy as np

from labrig.store.diskio import DirectFile, aligned_empty
from labrig.errors import DiskSpaceError, TrialFileError
from labrig.store.create import allocate, claim, h5_file, is_enospc, offsets_of, remove_quietly
# The layout's shared pieces and the reader live in two sibling modules (this
# one would be 650 lines otherwise); labrig.store.trial stays the one import path.
from labrig.store.layout import (_PER_FRAME, PARTIAL_SUFFIX, RGB_CHUNK, SCHEMA, SCHEMA_VERSION,  # noqa: F401
                                 CameraSpec, TrialMeta, _json, _partial, _write_calibration, check_free_space,
                                 estimate_trial_bytes, has_control, metadata_reserve, printable, safe_name,
                                 trial_path)
from labrig.store.reader import (TrialReader, _open, attach_calibration, list_tracking_runs,  # noqa: F401
                                 read_run_provenance,
                                 open_trial, read_tracking_run, validate, write_tracking_run)

logger = logging.getLogger(__name__)


def find_partials(data_dir: str | Path) -> list[Path]:
    """Unfinished trials (``*.h5.partial``) under *data_dir*: killed, or saving interrupted."""
    root = Path(data_dir)
    return sorted(root.rglob("*.h5" + PARTIAL_SUFFIX)) if root.is_dir() else []


def partial_in_use(partial: str | Path) -> bool:
    """True while a live process is writing *partial* (it holds the writer's lock)."""
    try:
        f = DirectFile(partial, direct=False)
    except OSError:
        return False
    try:
        f.lock()
        return False
    except TrialFileError:
        return True
    finally:
        f.close()


# ---------------------------------------------------------------- writer
class TrialWriter:
    """Write one trial. Create with :meth:`create` (or :meth:`resume`); always :meth:`close`."""

    def __init__(self, path: Path, partial: Path, cameras: list[CameraSpec], n_frames: int,
                 offsets: dict, rgb_tiles: dict, keep_raw: bool):
        self.path, self.partial, self.cameras, self.n_frames = path, partial, cameras, n_frames
        self._offsets = offsets          # (cam, dataset) -> byte offset of a contiguous dataset
        self._rgb_tiles = rgb_tiles      # cam -> (chunk offsets (F, T), tile origins, tile shape, whole)
        self.keep_raw = keep_raw
        self.file = DirectFile(partial)
        self._attrs: dict[str, Any] = {}
        self._groups: dict[str, dict] = {}
        self._clock = None
        self.frames_written = np.zeros(len(cameras), dtype=np.int64)
        self.rgb_written = np.zeros(len(cameras), dtype=np.int64)
        self.bytes_written = 0
        self.closed = False
        self.rate_hz = float("nan")
        self._count_lock = threading.Lock()

    # ---- creation
    @classmethod
    def create(cls, path: str | Path, *, cameras: list[CameraSpec], n_frames: int, rate_hz: float,
               meta: TrialMeta, store_rgb: bool = True, store_raw: bool = False, capture_raw: bool = False,
               rig_config: dict | None = None, calibration=None, check_disk: bool = True) -> "TrialWriter":
        """A new trial at *path* (first as ``<path>.partial``). *capture_raw*: raw frames are written
        during capture and debayered from the file; they are dropped at close unless *store_raw*."""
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
        if path.exists():
            raise TrialFileError(f"{path} already exists: labrig never overwrites a trial")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise TrialFileError(f"cannot create the trial directory {path.parent}: {exc.strerror or exc}") from exc
        need = estimate_trial_bytes(cameras, n_frames, store_rgb, store_raw, capture_raw)
        if check_disk:
            check_free_space(path.parent, need)
        claim(partial)                       # from here on the partial is ours to clean up
        try:
            size = allocate(partial, cameras, n_frames, rate_hz, meta, store_rgb=store_rgb, store_raw=store_raw,
                            capture_raw=capture_raw, rig_config=rig_config, calibration=calibration)
            with h5_file(partial, "r") as f:
                offsets, tiles = offsets_of(f, cameras, n_frames)
            w = cls(path, partial, list(cameras), n_frames, offsets, tiles, keep_raw=store_raw)
            try:
                w.file.lock()
                w.file.reserve(size + metadata_reserve(len(cameras), n_frames))
            except BaseException:
                w.file.close()
                raise
        except DiskSpaceError:
            remove_quietly(partial)
            raise
        except BaseException as exc:
            remove_quietly(partial)
            if isinstance(exc, TrialFileError) or not isinstance(exc, Exception):
                raise
            if is_enospc(exc):
                raise DiskSpaceError(f"disk full while creating {partial}") from exc
            raise TrialFileError(f"cannot create trial file {partial}: {exc}") from exc
        w.rate_hz = float(rate_hz)
        return w

    @classmethod
    def resume(cls, partial: str | Path) -> "TrialWriter":
        """Reopen an unfinished ``.partial`` trial to finish saving it (see labrig.acquire.saving)."""
        partial = Path(partial)
        if not partial.name.endswith(PARTIAL_SUFFIX):
            raise TrialFileError(f"{partial} is not an unfinished trial (no {PARTIAL_SUFFIX} suffix)")
        path = partial.with_name(partial.name[:-len(PARTIAL_SUFFIX)])
        with TrialReader(partial) as r:
            cameras, n = list(r.cameras), r.n_frames
            keep_raw = bool(r._f.attrs.get("keep_raw", True))
            offsets, tiles = offsets_of(r._f, cameras, n)
            w = cls(path, partial, cameras, n, offsets, tiles, keep_raw)
            w.rate_hz = r.rate_hz
        return w

    # ---- frames
    def _pwrite(self, data, offset: int) -> None:
        n = self.file.pwrite(data, offset)
        with self._count_lock:
            self.bytes_written += n

    def _check(self, cam: int, frame: int) -> CameraSpec:
        if self.closed:
            raise TrialFileError("trial writer is closed")
        if not 0 <= cam < len(self.cameras):
            raise TrialFileError(f"no camera index {cam}")
        if not 0 <= frame < self.n_frames:
            raise TrialFileError(f"frame {frame} outside 0..{self.n_frames - 1}")
        return self.cameras[cam]

    def has_raw(self) -> bool:
        return (0, "raw") in self._offsets

    def has_rgb(self) -> bool:
        return 0 in self._rgb_tiles

    def write_raw(self, cam: int, frame: int, raw: np.ndarray, *, counter: int = -1,
                  cam_timestamp: float = float("nan"), host_time: float = float("nan"),
                  pulse: int | None = None) -> None:
        """Raw pixels of one captured frame, then its record (the frame counts once the flag is down)."""
        c = self._check(cam, frame)
        if (cam, "raw") not in self._offsets:
            raise TrialFileError("this trial file was created without raw frames")
        if raw.shape != (c.height, c.width) or raw.dtype != np.uint8:
            raise TrialFileError(f"raw frame {raw.shape} {raw.dtype} != {(c.height, c.width)} uint8 for {c.name}")
        self._pwrite(raw, self._offsets[(cam, "raw")] + frame * raw.nbytes)
        self._meta(cam, frame, 0, -1 if pulse is None else pulse, counter, cam_timestamp, host_time)
        self.frames_written[cam] += 1

    def read_raw(self, cam: int, frame: int, out: np.ndarray | None = None) -> np.ndarray:
        c = self._check(cam, frame)
        if out is None:
            out = aligned_empty((c.height, c.width))
        self.file.pread_into(out, self._offsets[(cam, "raw")] + frame * c.height * c.width)
        return out

    def rgb_buffer(self, cam: int) -> tuple[np.ndarray, np.ndarray]:
        """(aligned chunk buffer, its (H, W, 3) view): debayer into the view, then write_rgb(view, buffer)
        writes the frame without copying (full-width chunks)."""
        c = self.cameras[cam]
        _, origins, (th, tw), _ = self._rgb_tiles[cam]
        tiled = aligned_empty((len(origins) * th * tw * 3,))
        if tw == c.width:
            tiled[c.height * c.width * 3:] = 0
            return tiled, tiled[:c.height * c.width * 3].reshape(c.height, c.width, 3)
        return tiled, np.empty((c.height, c.width, 3), np.uint8)

    def write_rgb(self, cam: int, frame: int, rgb: np.ndarray, tiled: np.ndarray | None = None) -> None:
        """RGB pixels of one frame into its chunks (one aligned write per run of chunks on disk),
        then the row's rgb_saved flag. *tiled*: a scratch buffer from :meth:`rgb_buffer`."""
        c = self._check(cam, frame)
        if cam not in self._rgb_tiles:
            raise TrialFileError("this trial file was created without RGB frames")
        if rgb.shape != (c.height, c.width, 3):
            raise TrialFileError(f"RGB frame shape {rgb.shape} != {(c.height, c.width, 3)} for {c.name}")
        offsets, origins, (th, tw), _ = self._rgb_tiles[cam]
        ny, nx = -(-c.height // th), -(-c.width // tw)
        chunk = th * tw * 3
        if tiled is None or tiled.size != ny * nx * chunk:
            tiled = aligned_empty((ny * nx * chunk,))
        t = tiled.reshape(ny, nx, th, tw, 3)
        if nx == 1 and np.shares_memory(rgb, tiled):
            pass                                        # debayered in place into the chunk buffer
        elif nx == 1:
            tiled.reshape(ny * th, tw, 3)[:c.height] = rgb
        elif ny * th == c.height and nx * tw == c.width:
            t[...] = rgb.reshape(ny, th, nx, tw, 3).transpose(0, 2, 1, 3, 4)
        else:                                           # edge tiles: HDF5 stores full chunks
            pad = np.zeros((ny * th, nx * tw, 3), np.uint8)
            pad[:c.height, :c.width] = rgb
            t[...] = pad.reshape(ny, th, nx, tw, 3).transpose(0, 2, 1, 3, 4)
        offs = offsets[frame]
        cuts = np.flatnonzero(np.diff(offs) != chunk) + 1      # runs of chunks that follow each other on disk
        for i0, i1 in zip(np.r_[0, cuts], np.r_[cuts, len(offs)]):
            self._pwrite(tiled[i0 * chunk:i1 * chunk], int(offs[i0]))
        self._pwrite(b"\x01", self._offsets[(cam, "rgb_saved")] + frame)
        with self._count_lock:
            self.rgb_written[cam] += 1

    def write_frame(self, cam: int, frame: int, *, rgb=None, raw=None, counter: int = -1,
                    cam_timestamp: float = float("nan"), host_time: float = float("nan"),
                    pulse: int | None = None) -> None:
        """Store one frame (RGB and/or raw) and its metadata at row *frame* (= its pulse number)."""
        c = self._check(cam, frame)
        if raw is None and rgb is None:
            raise TrialFileError("write_frame needs rgb and/or raw")
        if raw is not None:
            if (cam, "raw") not in self._offsets:
                raise TrialFileError("this trial file was created without raw frames")
            raw = np.ascontiguousarray(raw, dtype=np.uint8)
            if raw.shape != (c.height, c.width):
                raise TrialFileError(f"raw frame shape {raw.shape} != {(c.height, c.width)} for {c.name}")
            self._pwrite(raw, self._offsets[(cam, "raw")] + frame * raw.nbytes)
        if rgb is not None:
            self.write_rgb(cam, frame, np.asarray(rgb, dtype=np.uint8))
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
    def set_attrs(self, **attrs) -> None:
        self._attrs.update(attrs)

    def set_triggerbox(self, settings: dict) -> None:
        self._groups.setdefault("triggerbox", {})["settings_json"] = _json(settings)

    def set_clock(self, samples, fit: dict) -> None:
        self._clock = (np.asarray(samples, dtype=np.float64).reshape(-1, 4), fit)

    def set_summary(self, summary: dict) -> None:
        self._groups.setdefault("summary", {})["summary_json"] = _json(summary)

    def flush(self) -> None:
        """Push written frames to the disk (they survive a power cut from here on)."""
        self.file.sync()

    def close(self, complete: bool = True, reason: str = "", *, final: bool = True) -> Path:
        """Finish the file; returns its path. *final*: drop unkept raw frames and rename the file to its
        final name; otherwise it stays a resumable ``.partial`` (RGB not all saved)."""
        if self.closed:
            return self.path if final else self.partial
        self.closed = True
        try:
            self.file.sync()
        except OSError as exc:
            logger.warning("fsync of %s failed: %s", self.partial, exc)
        self.file.close()
        try:
            with h5_file(self.partial, "r+") as f:
                if final and not self.keep_raw:
                    for c in reversed(self.cameras):   # last-allocated first: each freed block ends the file
                        # (raw was only the capture path: debayered, so dropped; the file shrinks)
                        g = f["cameras"][c.name]
                        if "raw" in g and "rgb" in g:
                            del g["raw"]
                for g, attrs in self._groups.items():
                    f[g].attrs.update(attrs)
                if self._clock is not None:
                    s, fit = self._clock
                    if "clock_samples" in f["triggerbox"]:
                        del f["triggerbox"]["clock_samples"]
                    d = f["triggerbox"].create_dataset("clock_samples", data=s)
                    d.attrs["columns"] = "send_time_s,pulse_count,fraction,recv_time_s"
                    f["triggerbox"].attrs["clock_fit_json"] = _json(fit)
                f.attrs.update(self._attrs)
                f.attrs["end_time"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds")
                f.attrs["complete"] = bool(complete and final)
                f.attrs["incomplete_reason"] = "" if complete and final else (reason or "incomplete")
        except Exception as exc:    # noqa: BLE001 - any HDF5 failure: the frames stay in the .partial
            kind = DiskSpaceError if is_enospc(exc) else TrialFileError
            raise kind(f"could not finalise {self.partial} (its frames are still in it): {exc}") from exc
        if not final:
            return self.partial
        try:
            os.link(self.partial, self.path)   # fails if the final name exists: never overwrite
        except FileExistsError as exc:
            raise TrialFileError(f"{self.path} appeared meanwhile; trial kept as {self.partial}") from exc
        except OSError:                        # no hard links here (some network filesystems)
            if self.path.exists():
                raise TrialFileError(f"{self.path} appeared meanwhile; trial kept as {self.partial}") from None
            os.rename(self.partial, self.path)
            return self.path
        os.unlink(self.partial)
        return self.path

    def __enter__(self):
        return self

    def __exit__(self, et, ev, tb):
        if not self.closed:
            self.close(complete=et is None, reason="" if et is None else f"{et.__name__}: {ev}")
