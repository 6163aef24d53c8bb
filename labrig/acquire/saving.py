"""Debayer raw frames from the trial file into its RGB rows: during, after, or long after the trial.

Why it exists: the raw frames are on disk as soon as they are captured
(labrig.acquire.diskwriter), so the RGB is made from the file, never from RAM
that a killed process would lose. The saver walks rows in pulse order and
handles a row of a camera as soon as it is *decided* (written, or known
missing because the camera already delivered a later pulse or finished);
two worker threads each read a raw frame (O_DIRECT), debayer it and write its
chunks in one aligned write, then flag the row ``rgb_saved``. A missing row is
marked missing at its pulse, never closed up. The same loop resumes an
unfinished file (:func:`resume_save`): only rows not yet saved are done.
A write error (disk full) stops the saver; what was written stays readable
and the error is reported, not swallowed. A cancel stops it between frames.
"""
from __future__ import annotations

import collections
import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable

import numpy as np

from labrig.bayer import debayer
from labrig.store.diskio import aligned_empty
from labrig.store.inbox import notify_saved
from labrig.errors import LabrigError, TrialFileError
from labrig.acquire.spool import discard, held_frames
from labrig.store.trial import PARTIAL_SUFFIX, TrialReader, TrialWriter, find_partials  # noqa: F401

logger = logging.getLogger(__name__)

SAVE, MISSING, DONE, WAIT = "save", "missing", "done", "wait"


class Saver:
    """Saves rows decided by *decide(cam, row) -> SAVE | MISSING | DONE | WAIT*."""

    def __init__(self, writer: TrialWriter, bayers: list[str | None], decide: Callable[[int, int], str], *,
                 store_rgb: bool = True, progress: Callable[[int, int], None] | None = None,
                 on_error: Callable[[LabrigError], None] | None = None, workers: int = 2):
        self.writer, self.bayers, self.decide = writer, bayers, decide
        self.store_rgb, self.progress, self.on_error = store_rgb, progress, on_error
        self.n_frames, self.n_cams = writer.n_frames, len(writer.cameras)
        self.cancel = threading.Event()
        self.error: LabrigError | None = None
        self.next_row = 0
        self.rows_saved = 0              # RGB frames written by this saver
        self.rgb_bytes = self.raw_bytes = 0
        self.seconds = 0.0
        self.workers = max(1, workers)
        self._local = threading.local()
        self._lock = threading.Lock()

    def _scratch(self, cam: int):
        loc = self._local
        if getattr(loc, "cam", None) != cam:
            c = self.writer.cameras[cam]
            loc.cam, loc.raw = cam, aligned_empty((c.height, c.width))
            loc.tiled, loc.rgb = self.writer.rgb_buffer(cam)
        return loc

    def _save_one(self, c: int, k: int) -> None:
        s = self._scratch(c)
        raw = self.writer.read_raw(c, k, s.raw)
        if self.bayers[c]:
            rgb = debayer(raw, self.bayers[c], out=s.rgb)
        else:
            s.rgb[...] = raw[..., None]
            rgb = s.rgb
        self.writer.write_rgb(c, k, rgb, tiled=s.tiled)
        with self._lock:
            self.rows_saved += 1
            self.rgb_bytes += rgb.nbytes
            self.raw_bytes += raw.nbytes

    def run(self, poll_s: float = 0.002) -> None:
        """Save every row; returns when all rows are handled, on cancel, or on a write error."""
        t0 = time.perf_counter()
        inflight: collections.deque = collections.deque()
        pool = ThreadPoolExecutor(self.workers, thread_name_prefix="trial-saver") if self.store_rgb else None
        try:
            for k in range(self.next_row, self.n_frames):
                for c in range(self.n_cams):
                    while (d := self.decide(c, k)) == WAIT:
                        if self.cancel.is_set():
                            return
                        time.sleep(poll_s)
                    if self.cancel.is_set() or self.error is not None:
                        return
                    if d == MISSING:
                        self.writer.mark_missing(c, k, pulse=k)
                    elif d == SAVE and pool is not None:
                        inflight.append((k, pool.submit(self._save_one, c, k)))
                    while inflight and (len(inflight) > 4 * self.workers or inflight[0][1].done()):
                        self._collect(inflight.popleft())
                self._advance(inflight[0][0] if inflight else k + 1)
            while inflight:
                self._collect(inflight.popleft())
            self._advance(self.n_frames)
        except LabrigError as exc:    # DiskSpaceError, TrialFileError from the writer: reported by the caller
            self.error = exc
            logger.error("saving stopped at row %d: %s", self.next_row, exc)
            if self.on_error is not None:
                self.on_error(exc)
        finally:
            if pool is not None:
                for _, f in inflight:
                    f.cancel()
                pool.shutdown(wait=True)      # a frame being written is finished, not torn
            self.seconds += time.perf_counter() - t0

    def _collect(self, item) -> None:
        k, fut = item
        fut.result()                  # re-raises a worker's LabrigError here

    def _advance(self, row: int) -> None:
        if row > self.next_row:
            self.next_row = row
            if self.progress is not None:
                self.progress(row, self.n_frames)


def live_decider(buffers, last_index: list[int], finished: list[threading.Event], disk) -> Callable[[int, int], str]:
    """Decisions during and right after a capture (rows decided as frames reach the disk)."""
    def decide(c: int, k: int) -> str:
        b = buffers[c]
        if b.written[k]:
            return SAVE
        if b.received[k]:          # captured, on its way to disk (or lost with a failed disk writer)
            return DONE if disk.error is not None else WAIT
        return MISSING if last_index[c] > k or finished[c].is_set() else WAIT
    return decide


class ResumeResult:
    def __init__(self, path: Path, complete: bool, reason: str, saved: int, pending: int, seconds: float):
        self.path, self.complete, self.reason = path, complete, reason
        self.saved, self.pending, self.seconds = saved, pending, seconds

    def format(self) -> str:
        state = "complete" if self.complete else f"INCOMPLETE: {self.reason}"
        more = f"; {self.pending} frames still to debayer (run it again)" if self.pending else ""
        return f"resumed {self.path}: {self.saved} frames debayered in {self.seconds:.1f} s; trial {state}{more}"


def resume_save(partial: str | Path, *, progress: Callable[[int, int], None] | None = None,
                cancel: threading.Event | None = None) -> ResumeResult:
    """Finish an unfinished trial: debayer every raw frame not yet in RGB, then close it under its
    final name (kept ``.partial`` when cancelled again). A trial killed during capture keeps every
    frame that reached the disk and is marked incomplete with that reason."""
    partial = Path(partial)
    if not partial.name.endswith(PARTIAL_SUFFIX) and partial.with_name(partial.name + PARTIAL_SUFFIX).exists():
        partial = partial.with_name(partial.name + PARTIAL_SUFFIX)
    with TrialReader(partial) as r:
        a = r._f.attrs
        captured = "capture_complete" in a
        cap_complete = bool(a.get("capture_complete", False))
        cap_reason = str(a.get("capture_reason", ""))
        bayers = [c.bayer for c in r.cameras]
        missing = [r.missing(i) for i in range(len(r.cameras))]
        has_rgb = r.has_rgb(0)
        saved = [r._read(i, "rgb_saved").astype(bool) if has_rgb and "rgb_saved" in r._cam(i)
                 else np.ones(r.n_frames, bool) for i in range(len(r.cameras))]
        summary = r.summary
    w = TrialWriter.resume(partial)
    w.file.lock()
    recovered = _salvage(w, partial, missing)
    if has_rgb and not w.has_raw():
        w.close(False, "RGB rows unsaved and no raw frames to make them from", final=False)
        raise TrialFileError(f"{partial}: some RGB rows are not saved and the raw frames are gone")
    last = max((int(np.flatnonzero(~m).max()) for m in missing if (~m).any()), default=-1)

    def decide(c: int, k: int) -> str:
        if missing[c][k]:
            return MISSING
        return DONE if saved[c][k] else SAVE

    saver = Saver(w, bayers, decide, store_rgb=has_rgb, progress=progress)
    if cancel is not None:
        saver.cancel = cancel
    try:
        saver.run()
    except BaseException:
        w.close(False, "saving interrupted while resuming; resume again", final=False)
        raise
    if not captured:
        cap_complete = False
        cap_reason = (f"the recorder was killed or crashed during capture; the frames on disk were kept "
                      f"(last pulse {last})")
        if recovered:
            cap_reason += f", {recovered} of them recovered from the shared-memory frame ring"
    pending = sum(int((~m & ~s).sum()) for m, s in zip(missing, saved)) - saver.rows_saved
    if saver.error is not None or saver.cancel.is_set() or pending > 0:
        why = f"saving stopped: {saver.error}" if saver.error else "saving interrupted"
        path = w.close(False, f"{why}; raw frames kept; resume with `labrig record --resume-save`", final=False)
        return ResumeResult(path, False, why, saver.rows_saved, pending, saver.seconds)
    summary = dict(summary or {})
    summary.update({"rgb_pending": 0, "resumed": True,
                    "complete": cap_complete, "reason": cap_reason})
    if not summary.get("cameras"):
        summary["cameras"] = [{"name": c.name, "expected": w.n_frames, "received": int((~m).sum()),
                               "n_missing": int(m.sum())} for c, m in zip(w.cameras, missing)]
    w.set_summary(summary)
    path = w.close(cap_complete, cap_reason, final=True)
    if cap_complete:
        notify_saved(path)   # a resumed trial reaches the lab store's workers like a saved one
    return ResumeResult(path, cap_complete, cap_reason, saver.rows_saved, 0, saver.seconds)


def _salvage(w: TrialWriter, partial: Path, missing: list[np.ndarray]) -> int:
    """Write the frames a killed recorder still held in its shared-memory spools (labrig.acquire.spool)
    into their rows, update *missing*, delete the spools; returns how many were written."""
    n = 0
    for c, held in enumerate(held_frames(partial)):
        if c >= len(missing):
            break
        for h in held:
            if 0 <= h.pulse < len(missing[c]) and missing[c][h.pulse]:
                w.write_raw(c, h.pulse, h.pixels, counter=h.counter, cam_timestamp=h.cam_ts,
                            host_time=h.host_t, pulse=h.pulse)
                missing[c][h.pulse] = False
                n += 1
    if n:
        w.flush()
        logger.info("%s: %d queued frames recovered from the frame spool", partial, n)
    discard(partial)
    return n
