"""Corrections on the Review screen: initial paw positions, corrections, re-tracking, saving a new run.

Kept apart from the viewing code (review.py). Placing a paw before the
trial is tracked writes the init file (labrig.track.init.write_points);
after tracking a click is a correction, ``track_trial(..., corrections=,
from_run=, from_frame=)`` re-tracks forward from the first one in a thread
worker, and labrig.store.trial.write_tracking_run stores the result as a new run
whose parent is the run it corrects.
"""
from __future__ import annotations

import threading

from textual import work

from labrig.tui.core import core
from labrig.tui.screens.track import camera_sides, init_path, run_summary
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
            return
        if self.run is None:
            self.save_init()
        elif self.unsaved:
            self.close_reader()
            self.save_run_worker(self.path, self.run)
        else:
            self.status("nothing new to save: correct a paw (click/enter) and re-track (r) first")

    def save_init(self) -> None:
        try:
            Points = core("labrig.track.init", "Points", "writing the init file")
            write_points = core("labrig.track.init", "write_points", "writing the init file")
            check = core("labrig.track.init", "check_complete", "writing the init file")
            pts = Points(dict(self.init))
            first = min((f for f, _, _ in self.init), default=0)
            check(pts, first, [c.side for c in self.reader.cameras])
            write_points(pts, init_path(self.path), self.reader.camera_names)
        except Exception as exc:
            self.app.show_error(exc, "saving the initial paw positions")
            return
        self.init_dirty = False
        self.status(f"saved {init_path(self.path).name}: track it on the Track screen (4, t)")

    def action_retrack(self) -> None:
        if self.run is None or not self.corrections or self._cancel is not None:
            self.status("re-tracking needs a tracked trial and at least one correction (click/enter)")
            return
        self._cancel = threading.Event()
        self.status("re-tracking from frame %d ..." % min(f for f, _, _ in self.corrections))
        self.retrack_worker(self.path, self.run, dict(self.corrections), self._cancel)

    @work(thread=True, exclusive=True, group="retrack", exit_on_error=False)
    def retrack_worker(self, path, run, corrections, cancel) -> None:
        app = self.app
        new = None
        try:
            track_trial = core("labrig.track.pipeline", "track_trial", "re-tracking")
            Points = core("labrig.track.init", "Points", "re-tracking")
            init = str(init_path(path)) if init_path(path).exists() else None
            start = min(f for f, _, _ in corrections)
            params = {k: v for k, v in (run.params or {}).items() if k in _param_names()}
            new = track_trial(path, init, params=params, corrections=Points(corrections), from_run=run,
                              from_frame=start, method=run.method or "full", cancel=cancel.is_set,
                              progress=lambda d, t: app.call_from_thread(self._progress, d, t))
            new.parent = self.run_name or None
            new.note = (new.note + "; " if new.note else "") + f"corrected in the TUI at {len(corrections)} position(s)"
        except Exception as exc:
            self.fail(exc, "re-tracking")
        app.call_from_thread(self._retracked, new)

    def _progress(self, done: int, total: int) -> None:
        self.status(f"re-tracking: frame {done}/{total}")

    def _retracked(self, new) -> None:
        self._cancel = None
        if new is not None:
            self.run, self.unsaved = new, True
            sides = [c.side for c in self.reader.cameras] if self.reader is not None else \
                camera_sides(self.app.config, new)
            self.status("re-tracked (unsaved): w saves it as a new tracking run · " + run_summary(new, sides))
            self.show(keep_status=True)

    @work(thread=True, exclusive=True, group="retrack", exit_on_error=False)
    def save_run_worker(self, path, run) -> None:
        try:
            write = core("labrig.store.trial", "write_tracking_run", "saving the tracking run")
            name = write(path, run)
        except Exception as exc:
            self.fail(exc, "saving the tracking run")
            self.app.call_from_thread(self.reopen)
            return
        self.app.call_from_thread(self._saved, name)

    def _saved(self, name: str) -> None:
        self.reopen()
        self.run_name, self.unsaved, self.corrections = name, False, {}
        self.status(f"saved as {name}")
        self.show(keep_status=True)


def _param_names() -> set:
    TrackParams = core("labrig.track.params", "TrackParams", "tracking parameters")
    return set(TrackParams().to_dict())
