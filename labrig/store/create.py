"""Allocating a new trial file: every dataset placed up front, aligned, and its disk space reserved.

Part of labrig.trial (import from there). Why it exists: frames are written
with ``pwrite`` (O_DIRECT for whole aligned frames) at fixed file offsets
while they are captured, so HDF5 metadata never changes during a trial and a
killed writer leaves a readable file. Here the file is created exclusively
(``O_EXCL``: a second writer of the same trial fails, and only a file this
process created is ever cleaned up), every dataset is allocated with 4 KiB
alignment (raw datasets last, so dropping them after debayering shrinks the
file), and the whole file plus a reserve for the final metadata is
``fallocate``d, so a full disk is found before arming, not in the middle.
The superblock is the HDF5 1.8 format: it has no "open for write" flag that a
crash could leave set and lock every reader out.
"""
from __future__ import annotations

import errno
import os
from pathlib import Path

import h5py
import numpy as np

from labrig import __version__
from labrig.store.diskio import ALIGN
from labrig.errors import DiskSpaceError, TrialFileError
from labrig.store.layout import (_PER_FRAME, RGB_CHUNK, SCHEMA, SCHEMA_VERSION, CameraSpec, TrialMeta, _json,
                                 _write_calibration, metadata_reserve)  # noqa: F401

def h5_file(path: Path, mode: str) -> h5py.File:
    """Open or create a trial HDF5 file with the trial's format (1.8 superblock, 4 KiB alignment)."""
    fapl = h5py.h5p.create(h5py.h5p.FILE_ACCESS)
    fapl.set_alignment(ALIGN, ALIGN)
    fapl.set_meta_block_size(1 << 20)    # metadata in one early block, so the raw frames end the file
    fapl.set_libver_bounds(h5py.h5f.LIBVER_V18, h5py.h5f.LIBVER_V18)
    if mode == "w":
        fid = h5py.h5f.create(str(path).encode(), h5py.h5f.ACC_TRUNC, fapl=fapl)
    else:
        fid = h5py.h5f.open(str(path).encode(), h5py.h5f.ACC_RDWR if mode == "r+" else h5py.h5f.ACC_RDONLY,
                            fapl=fapl)
    return h5py.File(fid)


def claim(partial: Path) -> None:
    """Create *partial* exclusively: it is then this process's file (and only then may it remove it)."""
    try:
        fd = os.open(partial, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError as exc:
        raise TrialFileError(f"{partial} already exists (another recorder is writing this trial, or an "
                             "earlier one was interrupted: `labrig record --resume-save` it)") from exc
    except OSError as exc:
        raise TrialFileError(f"cannot create trial file {partial}: {exc.strerror or exc}") from exc
    os.close(fd)


def allocate(partial: Path, cameras: list[CameraSpec], n_frames: int, rate_hz: float, meta: TrialMeta, *,
             store_rgb: bool, store_raw: bool, capture_raw: bool, rig_config: dict | None,
             calibration) -> int:
    """Write the empty trial layout into the claimed *partial*; returns the HDF5 end of file."""
    with h5_file(partial, "w") as f:
        a = f.attrs
        a.update({"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "labrig_version": __version__,
                  "trial_id": meta.trial_id, "subject": meta.subject, "session": meta.session,
                  "trial": meta.trial, "rig": meta.rig, "operator": meta.operator, "note": meta.note,
                  "start_time": meta.start_time, "end_time": "", "n_frames": int(n_frames),
                  "rate_hz": float(rate_hz), "rate_units": "Hz", "complete": False,
                  "incomplete_reason": "writer did not finish (still recording, killed or crashed)",
                  "image_origin": "upper-left", "pixel_base": 0, "keep_raw": bool(store_raw),
                  "coordinates": "x right, y down, 0-based pixel centres"})
        f.create_group("config").attrs["rig_config_json"] = _json(rig_config or {})
        f.create_group("triggerbox")
        f.create_group("summary").attrs["summary_json"] = "{}"
        f.create_group("tracking")
        cams = f.create_group("cameras")
        groups = []
        for i, c in enumerate(cameras):
            g = cams.create_group(c.name)
            groups.append(g)
            g.attrs.update({"index": i, "width": c.width, "height": c.height,
                            "bayer": c.bayer or "", "side": c.side, "serial": c.serial})
            for name, (dt, fill, units) in _PER_FRAME.items():
                d = contiguous(g, name, (n_frames,), dt)
                d[...] = fill
                d.attrs["units"] = units
            if store_rgb:
                d = contiguous(g, "rgb_saved", (n_frames,), np.uint8)
                d[...] = 0
                d.attrs["units"] = "1 = the rgb row holds this frame (0: debayer it from raw)"
                d = chunked(g, "rgb", (n_frames, c.height, c.width, 3), RGB_CHUNK)
                d.attrs.update({"units": "DN", "channel_order": "RGB", "description": "debayered frames"})
        if calibration is not None:
            _write_calibration(f, calibration)
        if store_raw or capture_raw:      # last: the end of the file, so dropping them shrinks it
            for c, g in zip(cameras, groups):
                d = contiguous(g, "raw", (n_frames, c.height, c.width), np.uint8)
                d.attrs.update({"units": "DN", "bayer_pattern": c.bayer or "",
                                "description": "raw sensor mosaic, written during capture"})
        f.flush()
    return os.path.getsize(partial)


def offsets_of(f: h5py.File, cameras: list[CameraSpec], n_frames: int) -> tuple[dict, dict]:
    """(cam, dataset) -> byte offset of every contiguous dataset, and cam -> RGB tile table."""
    offsets, tiles = {}, {}
    for i, c in enumerate(cameras):
        g = f["cameras"][c.name]
        for name in (*_PER_FRAME, "rgb_saved", "raw"):
            if name in g:
                off = g[name].id.get_offset()
                if off is None:
                    raise TrialFileError(f"{f.filename}: dataset {c.name}/{name} has no storage (damaged)")
                offsets[(i, name)] = int(off)
        if "rgb" in g:
            tiles[i] = tile_table(g["rgb"], n_frames, c.height, c.width)
    return offsets, tiles


def contiguous(g, name, shape, dtype):
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_layout(h5py.h5d.CONTIGUOUS)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    dcpl.set_fill_time(h5py.h5d.FILL_TIME_NEVER)
    sid = h5py.h5s.create_simple(shape)
    tid = h5py.h5t.py_create(np.dtype(dtype))
    return h5py.Dataset(h5py.h5d.create(g.id, name.encode(), tid, sid, dcpl=dcpl))


def chunked(g, name, shape, chunk):
    chunk = tuple(min(c, s) for c, s in zip(chunk, shape))
    dcpl = h5py.h5p.create(h5py.h5p.DATASET_CREATE)
    dcpl.set_chunk(chunk)
    dcpl.set_alloc_time(h5py.h5d.ALLOC_TIME_EARLY)
    dcpl.set_fill_time(h5py.h5d.FILL_TIME_NEVER)
    sid = h5py.h5s.create_simple(shape)
    return h5py.Dataset(h5py.h5d.create(g.id, name.encode(), h5py.h5t.STD_U8LE, sid, dcpl=dcpl))


def tile_table(d, n_frames, h, w):
    """File offsets of every RGB chunk: (offsets (F, T) int64, [(y, x)] tile origins, (th, tw), whole).

    Read in one pass over the chunk index. *whole* is True when each frame's
    tiles are one run of bytes in tile order (then a frame is one write);
    writers split a frame into runs of consecutive chunks anyway.
    """
    _, th, tw, _ = d.chunks
    ids = d.id
    origins = [(y, x) for y in range(0, h, th) for x in range(0, w, tw)]

    ny, nx = -(-h // th), -(-w // tw)
    offsets = np.full((n_frames, ny * nx), -1, np.int64)

    def visit(info):      # one pass over the chunk index (a lookup per chunk is far slower)
        k, y, x, _ = info.chunk_offset
        offsets[k, (y // th) * nx + x // tw] = info.byte_offset
    ids.chunk_iter(visit)
    if (offsets < 0).any():
        raise TrialFileError(f"{ids.name!r}: RGB chunks missing from the chunk index (damaged file)")
    chunk_bytes = th * tw * 3
    whole = bool(np.all(offsets - offsets[:, :1] == np.arange(len(origins)) * chunk_bytes))
    return offsets, origins, (th, tw), whole


def remove_quietly(path: Path) -> None:
    """Remove a file this process created (never raises: the original error is what matters)."""
    try:
        path.unlink(missing_ok=True)
    except OSError:
        pass


def is_enospc(exc: BaseException) -> bool:
    while exc is not None:
        if isinstance(exc, DiskSpaceError) or getattr(exc, "errno", None) in (errno.ENOSPC, errno.EDQUOT):
            return True
        if "No space left" in str(exc):
            return True
        exc = exc.__cause__ or exc.__context__
    return False
