"""Corrections on the Review screen: initial paw positions, corrections, re-tracking, saving a new run.

Kept apart from the viewing code (review.py). Each worker is one call to
labrig.track.service: write_init (placing paws before the trial is
tracked), retrack (forward from the first correction; ``c`` cancels it)
and save_run (a new run whose parent is the run it corrects).
"""
from __future__ import annotations

import threading
import time

from textual import work

from labrig.track import service as tracking
from labrig.tui.widgets.image import ImageView


class CorrectionsMixin:
    """Actions of ReviewScreen that change tracking (needs reader, run, frame, cam, paw, init, corrections)."""

    # ---- correcting ------------------------------------------------------------------
    def on_image_view_clicked(self, event: ImageView.Clicked) -> None:
        self.action_place()

    def action_place(self) -> None:
        """Put the selected paw at the cursor: an initial position (no run yet) or a correction."""
        view = self.query_one("#frame", ImageView)
        if self.reader is None or view.cursor is None:
            return
        key = (self.frame, self.cam, self.paw)
        if self.run is None:
            self.init[key] = tuple(map(float, view.cursor))
            self.init_dirty = True
            self.action_paw()
        else:
            self.corrections[key] = tuple(map(float, view.cursor))
            self.show()

    def action_save(self) -> None:
        if self.reader is None:
            self.status("nothing to save: open a trial first (Track screen: 4, then v)")
            return
        if self._cancel is not None:
            self.status("re-tracking is running: wait for it (or c cancels), then w saves")
        elif self.run is None:
            self.save_init()
        elif self.unsaved:
            self.close_reader()
            self._wait = {"t0": time.monotonic(), "what": "saving the run", "done": 0, "total": 0,
                          "cancel": False}
            self.save_run_worker(self.path, self.run)
        else:
            self.status("nothing new to save: correct a paw (click/enter) and re-track (r) first")

    def save_init(self) -> None:
        try:
            out = tracking.write_init(self.path, self.init, self.reader)
        except Exception as exc:
            self.app.show_error(exc, "saving the initial paw positions (place the missing paws: p, click)")
            return
        self.init_dirty = False
        self.status(f"saved {out.name}: track it on the Track screen (4, t)")

    def action_retrack(self) -> None:
        if self._cancel is not None:
            return
        if self.run is None or not self.corrections:
            self.status("re-tracking needs a tracked trial and at least one correction (click/enter)")
            return
        self._cancel = threading.Event()
        self._wait = {"t0": time.monotonic(), "what": "re-tracking from frame %d" % min(
            f for f, _, _ in self.corrections), "done": 0, "total": 0, "cancel": True}
        self.refresh_bindings()
        self._tick()
        self.retrack_worker(self.path, self.run, dict(self.corrections), self._cancel)

    def action_cancel_retrack(self) -> None:
        if self._cancel is not None:
            self._cancel.set()
            self.status("cancelling the re-track: the frames re-tracked so far are kept (unsaved) ...")

    @work(thread=True, exclusive=True, group="retrack", exit_on_error=False)
    def retrack_worker(self, path, run, corrections, cancel) -> None:
        new = None
        try:
            new = tracking.retrack(path, run, corrections, parent=self.run_name, cancel=cancel.is_set,
                                   progress=lambda d, t: self.app.call_from_thread(self._progress, d, t))
        except Exception as exc:
            self.fail(exc, "re-tracking")
        self.app.call_from_thread(self._retracked, new)

    def _progress(self, done: int, total: int) -> None:
        if self._wait is not None:
            self._wait.update(done=done, total=total)

    def _retracked(self, new) -> None:
        self._cancel = None
        self._wait = None
        self.refresh_bindings()
        if new is not None:
            self.run, self.unsaved = new, True
            self.show_summary()
            self.show()
            self.status(("re-track cancelled: " if "cancelled" in (new.note or "") else "re-tracked: ")
                        + "w saves it as a new tracking run (the summary above stays until then)")
        else:
            self.show()

    @work(thread=True, exclusive=True, group="retrack", exit_on_error=False)
    def save_run_worker(self, path, run) -> None:
        try:
            name = tracking.save_run(path, run)
        except Exception as exc:
            self.fail(exc, "saving the tracking run")
            self.app.call_from_thread(self._save_failed)
            return
        self.app.call_from_thread(self._saved, name)

    def _save_failed(self) -> None:
        self._wait = None
        self.reopen()

    def _saved(self, name: str) -> None:
        self._wait = None
        self.reopen()
        self.run_name, self.unsaved, self.corrections = name, False, {}
        self.show_summary()
        self.show()
        self.status(f"saved as {name}")
