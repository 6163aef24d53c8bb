"""The disk writer thread: every captured raw frame into the trial file within milliseconds.

Why it exists: a frame kept only in RAM is lost when the recorder is killed.
Capture threads hand (camera, pulse, slot) to this one thread through a
queue and go straight back to their camera; the thread writes the pixels
with O_DIRECT at the row's offset in the preallocated raw dataset, then the
row's record (counter, timestamps, and last the ``missing`` flag), and gives
the slot back to the camera's ring. SIGKILL at any moment therefore leaves
every frame written readable and marked, and the frames still queued held in
the ring's shared-memory spool (labrig.acquire.spool), from which a resume
writes them. A write
error (disk full) ends the trial through *on_error*; the frames written stay.
"""
from __future__ import annotations

import logging
import queue
import threading
import time
from typing import Callable

import numpy as np

from labrig.acquire.buffers import CameraBuffer
from labrig.errors import LabrigError

logger = logging.getLogger(__name__)


class DiskWriter:
    def __init__(self, writer, buffers: list[CameraBuffer], on_error: Callable[[LabrigError], None] | None = None):
        self.writer, self.buffers, self.on_error = writer, buffers, on_error
        self._q: queue.SimpleQueue = queue.SimpleQueue()
        self.error: LabrigError | None = None
        self.max_lag_s = 0.0             # longest time a frame waited in the queue
        self.seconds = 0.0               # time spent writing
        self._thread = threading.Thread(target=self._run, name="trial-disk-writer", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def put(self, cam: int, k: int, slot: np.ndarray) -> None:
        """Called by a capture thread once buffers[cam].store(k, ...) is done; never blocks. The slot is
        marked held in its shared-memory spool first, so a kill from here on does not lose the frame."""
        b = self.buffers[cam]
        b.ring.hold(slot, k, int(b.counter[k]), float(b.cam_ts[k]), float(b.host_t[k]))
        self._q.put((cam, k, slot, time.perf_counter()))

    def finish(self, timeout: float | None = None) -> None:
        """Write everything queued, then stop the thread."""
        if self._thread.ident is None:
            return
        self._q.put(None)
        self._thread.join(timeout)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    @property
    def backlog(self) -> int:
        return self._q.qsize()

    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            cam, k, slot, t_put = item
            b = self.buffers[cam]
            try:
                if self.error is None:
                    t0 = time.perf_counter()
                    self.max_lag_s = max(self.max_lag_s, t0 - t_put)
                    self.writer.write_raw(cam, k, slot, counter=int(b.counter[k]), cam_timestamp=float(b.cam_ts[k]),
                                          host_time=float(b.host_t[k]), pulse=k)
                    self.seconds += time.perf_counter() - t0
                    b.written[k] = True
                    b.n_written += 1
            except LabrigError as exc:          # DiskSpaceError / TrialFileError: end the trial, keep what is written
                self.error = exc
                logger.error("writing raw frames failed: %s", exc)
                if self.on_error is not None:
                    self.on_error(exc)
            except Exception as exc:            # noqa: BLE001 - a bug must end the trial visibly, not hang it
                self.error = LabrigError(f"disk writer crashed: {exc!r}")
                if self.on_error is not None:
                    self.on_error(self.error)
            finally:
                b.ring.give(slot)
