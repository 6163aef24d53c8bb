"""Debayer the trial buffer into the trial file, row by row, during or after the capture.

Why it exists: debayering and writing 17 GB of RGB cannot keep up with 1.43
GB/s of raw frames on this kind of machine, but small ROIs or few cameras can.
The saver walks rows in pulse order and writes a row of a camera as soon as
it is *decided*: received, or known missing because the camera already
delivered a later pulse or finished. The same loop runs in a thread during the
trial (streaming) or after it. A missing row is written as missing at its
pulse, never closed up. A write error (disk full) stops the saver; what was
written stays readable and the error is reported, not swallowed.
"""
from __future__ import annotations

import threading
import time
from typing import Callable

import numpy as np

from labrig.acquire.buffers import CameraBuffer
from labrig.bayer import debayer
from labrig.errors import LabrigError


class Saver:
    def __init__(self, writer, buffers: list[CameraBuffer], bayers: list[str | None], *, store_rgb: bool = True,
                 store_raw: bool = False, progress: Callable[[int, int], None] | None = None,
                 on_error: Callable[[LabrigError], None] | None = None):
        self.writer, self.buffers, self.bayers = writer, buffers, bayers
        self.store_rgb, self.store_raw, self.progress, self.on_error = store_rgb, store_raw, progress, on_error
        self.n_frames = buffers[0].shape[0] if buffers else 0
        self.finished = [threading.Event() for _ in buffers]   # camera c delivers no more frames
        self.last_index = [-1] * len(buffers)                    # highest pulse received per camera
        self.cancel = threading.Event()
        self.error: LabrigError | None = None
        self.next_row = 0
        self.rows_saved = 0
        self.rgb_bytes = self.raw_bytes = 0
        self.seconds = 0.0
        self._rgb = [np.empty((b.shape[1], b.shape[2], 3), np.uint8) for b in buffers]

    def _decided(self, c: int, k: int) -> bool:
        b = self.buffers[c]
        return bool(b.received[k]) or self.last_index[c] > k or self.finished[c].is_set()

    def run(self, poll_s: float = 0.002) -> None:
        """Save every row; returns when all rows are written, on cancel, or on a write error."""
        t0 = time.perf_counter()
        try:
            for k in range(self.next_row, self.n_frames):
                for c in range(len(self.buffers)):
                    while not self._decided(c, k):
                        if self.cancel.is_set():
                            return
                        time.sleep(poll_s)
                    if self.cancel.is_set():
                        return
                    self._save_row(c, k)
                self.next_row = k + 1
                if self.progress is not None:
                    self.progress(k + 1, self.n_frames)
        except LabrigError as exc:    # DiskSpaceError, TrialFileError from the writer: reported by the recorder
            self.error = exc
            if self.on_error is not None:
                self.on_error(exc)
        finally:
            self.seconds += time.perf_counter() - t0

    def _save_row(self, c: int, k: int) -> None:
        b, w = self.buffers[c], self.writer
        if not b.received[k]:
            w.mark_missing(c, k, pulse=k)
            return
        raw = b.raw[k]
        rgb = None
        if self.store_rgb:
            rgb = debayer(raw, self.bayers[c], out=self._rgb[c]) if self.bayers[c] else np.repeat(
                raw[..., None], 3, axis=2)
            self.rgb_bytes += rgb.nbytes
        w.write_frame(c, k, rgb=rgb, raw=raw if self.store_raw else None, counter=int(b.counter[k]),
                      cam_timestamp=float(b.cam_ts[k]), host_time=float(b.host_t[k]), pulse=k)
        self.raw_bytes += raw.nbytes
        self.rows_saved += 1
