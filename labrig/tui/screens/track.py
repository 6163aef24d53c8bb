"""Track screen: the session's trials and their tracking status; start, cancel, progress, summary.

Tracking is labrig.track.pipeline.track_trial in a thread worker (progress
callback -> messages, cancel through a threading.Event); the run is stored
with labrig.store.trial.write_tracking_run, never overwriting an older run. The
initial paw positions are the trial's init file, ``<trial>.init.csv`` next
to the trial (written from clicks on the Review screen).
"""
from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.message import Message
from textual.widgets import DataTable, Input, ProgressBar, Static

from labrig.conventions import DEFAULT_CAMERA_SIDES, PAWS, paw_side
from labrig.store.tracks import STATUS
from labrig.tui.core import core
from labrig.tui.screens.base import AreaScreen


def init_path(trial: str | Path) -> Path:
    """Where the TUI keeps a trial's initial paw positions: ``<trial>.init.csv``."""
    p = Path(trial)
    return p.with_name(p.name.split(".h5")[0] + ".init.csv")


def run_summary(run, sides) -> str:
    """One line: collisions resolved, frames with a predicted / interpolated / remapped / lost paw (own paws).

    sides: each camera's side ("right"/"left"); a camera tracks only the two paws of its side.
    """
    kinds = [e.get("kind", "") for e in run.events]
    collisions = sum(k in ("collision_II_end", "collision_III", "swap") for k in kinds)
    own = np.array([[paw_side(p) == s for p in PAWS] for s in sides])[None]       # (1, C, P)

    def frames_with(status: str) -> int:
        return int(((run.status == STATUS[status]) & own).any(axis=(1, 2)).sum())
    predicted, remapped, lost = frames_with("predicted"), frames_with("remapped"), frames_with("lost")
    interpolated = frames_with("interpolated")
    text = (f"{run.n_frames} frames · collisions resolved {collisions} · frames with a paw predicted "
            f"{predicted}, interpolated {interpolated}, remapped {remapped}, lost {lost} · {run.runtime_s:.1f} s")
    return text + (f" · {run.note}" if run.note else "")


class TrackScreen(AreaScreen):
    AREA = "Track"
    AUTO_FOCUS = "#trials"
    BINDINGS = [Binding("t", "track", "Track"), Binding("c", "cancel", "Cancel"),
                Binding("m", "method", "Method"), Binding("k", "attach", "Attach cal"),
                Binding("r", "reload", "Reload"), Binding("v", "review", "Review it"),
                Binding("slash", "filter", "Filter", key_display="/")]
    DEFAULT_CSS = """
    TrackScreen #trials { height: 1fr; }
    TrackScreen #trackfilter { height: 1; border: none; padding: 0 1; }
    TrackScreen #trackphase { height: 1; padding: 0 1; }
    TrackScreen ProgressBar { padding: 0 1; }
    TrackScreen #tracksummary { height: 3; padding: 0 1; }
    """

    class Progressed(Message):
        def __init__(self, done: int, total: int) -> None:
            super().__init__()
            self.done, self.total = done, total

    def body(self) -> ComposeResult:
        yield Input(placeholder="/ filter: subject, session or trial name", id="trackfilter")
        yield DataTable(id="trials", cursor_type="row", zebra_stripes=True)
        yield Static("select a trial, t tracks it", id="trackphase")
        yield ProgressBar(id="trackbar", total=100, show_eta=False)
        yield Static("", id="tracksummary")

    def on_mount(self) -> None:
        self._cancel: threading.Event | None = None
        self.methods = list(core("labrig.track.params", "METHODS", "tracking methods"))
        self.method = self.methods[0]
        self.paths: list[str] = []
        self._df = None
        table = self.query_one("#trials", DataTable)
        for col in ("trial", "subject", "session", "frames", "calibration", "init", "tracking", "problems"):
            table.add_column(col, key=col)
        self.action_reload()

    def on_screen_resume(self) -> None:
        if self._cancel is None:
            self.action_reload()

    def action_reload(self) -> None:
        self.list_worker()

    @work(thread=True, exclusive=True, group="track-list", exit_on_error=False)
    def list_worker(self) -> None:
        app = self.app
        try:
            catalogue = core("labrig.store.catalogue", "catalogue", "listing trials")
            df = catalogue(app.data_dir) if Path(app.data_dir).exists() else None
        except Exception as exc:
            self.fail(exc, "listing the trials")
            return
        app.call_from_thread(self._listed, df)

    def action_filter(self) -> None:
        self.query_one("#trackfilter", Input).focus()

    def on_input_changed(self, event: Input.Changed) -> None:
        if event.input.id == "trackfilter":
            self._listed(self._df)

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if event.input.id == "trackfilter":
            self.query_one("#trials", DataTable).focus()

    def _listed(self, df) -> None:
        self._df = df
        table = self.query_one("#trials", DataTable)
        keep = table.cursor_row
        table.clear()
        self.paths = []
        if df is None or len(df) == 0:
            self.query_one("#trackphase", Static).update(f"no trials in {self.app.data_dir}: record one (2)")
            return
        words = self.query_one("#trackfilter", Input).value.lower().split()
        for row in df.itertuples():
            hay = f"{row.trial} {row.subject} {row.session}".lower()
            if not all(w in hay for w in words):                  # every word must match somewhere
                continue
            self.paths.append(row.path)
            init = "yes" if init_path(row.path).exists() else "no (Review: place paws)"
            table.add_row(str(row.trial), str(row.subject), str(row.session), str(row.frames), str(row.calibration),
                          init, str(row.tracking), str(row.problems)[:30], key=row.path)
        if keep is not None and 0 <= keep < len(self.paths):
            table.move_cursor(row=keep)
        phase = self.query_one("#trackphase", Static)
        if not self.paths:
            phase.update(f"no trial matches {' '.join(words)!r} (of {len(df)}); edit the filter (/)")
            self._no_match = True
        elif getattr(self, "_no_match", False):
            phase.update("select a trial, t tracks it")
            self._no_match = False

    def selected(self) -> str | None:
        table = self.query_one("#trials", DataTable)
        if not self.paths or table.cursor_row is None or not 0 <= table.cursor_row < len(self.paths):
            return None
        return self.paths[table.cursor_row]

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        self.action_track()

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        path = self.selected()
        if path is not None and self._cancel is None:
            self.summary_worker(path)

    @work(thread=True, exclusive=True, group="track-summary", exit_on_error=False)
    def summary_worker(self, path: str) -> None:
        """Show the latest run's summary of the highlighted trial."""
        app = self.app
        try:
            runs = core("labrig.store.trial", "list_tracking_runs", "reading tracking runs")(path)
            if not runs:
                text = f"{Path(path).name}: not tracked yet"
            else:
                run = core("labrig.store.trial", "read_tracking_run", "reading tracking runs")(path, runs[-1])
                text = f"{runs[-1]} ({run.method}): " + run_summary(run, camera_sides(app.config, run))
        except Exception as exc:          # an unreadable file shows as such, not as a dialog per keypress
            text = f"{Path(path).name}: cannot read its tracking runs: {exc}"
        app.call_from_thread(self.query_one("#tracksummary", Static).update, text)

    def action_method(self) -> None:
        """Cycle the tracking method (full = 3D Kalman + splines, the paper's; slic3d; slic2d)."""
        self.method = self.methods[(self.methods.index(self.method) + 1) % len(self.methods)]
        self.query_one("#trackphase", Static).update(f"method: {self.method} (t tracks the selected trial)")

    def action_attach(self) -> None:
        """Attach the calibration accepted on the Calibrate screen (else the config's) to the selected trial."""
        path = self.selected()
        if path is None or self._cancel is not None:
            return
        self.attach_worker(path)

    @work(thread=True, exclusive=True, group="track", exit_on_error=False)
    def attach_worker(self, path: str) -> None:
        app = self.app
        try:
            source = getattr(app, "saved_calibration", None) or app.config.calibration
            if source is None:
                raise LookupError("no calibration: accept one on the Calibrate screen (3) or set "
                                  "calibration in rig.toml")
            load_caldir = core("labrig.calibrate.report", "load_caldir", "loading the calibration")
            attach = core("labrig.store.trial", "attach_calibration", "attaching the calibration")
            attach(path, load_caldir(source))
        except Exception as exc:
            self.fail(exc, f"attaching a calibration to {Path(path).name}")
            return
        app.call_from_thread(self.query_one("#trackphase", Static).update,
                             f"{Path(path).name}: calibration {source} attached")
        app.call_from_thread(self.action_reload)

    def action_review(self) -> None:
        path = self.selected()
        if path:
            self.app.review_trial = Path(path)
            self.app.action_area("review")

    # ---- tracking ----------------------------------------------------------------
    def action_track(self) -> None:
        path = self.selected()
        phase = self.query_one("#trackphase", Static)
        if path is None or self._cancel is not None:
            return
        if not init_path(path).exists():
            phase.update(f"{Path(path).name}: no initial paw positions yet; place them on the Review screen "
                         "(v, then p/enter, w)")
            return
        self._cancel = threading.Event()
        phase.update(f"tracking {Path(path).name} ({self.method}) ...")
        self.track_worker(path, self._cancel)

    def action_cancel(self) -> None:
        if self._cancel is not None:
            self._cancel.set()
            self.query_one("#trackphase", Static).update("cancelling ...")

    @work(thread=True, exclusive=True, group="track", exit_on_error=False)
    def track_worker(self, path: str, cancel: threading.Event) -> None:
        app = self.app
        result = None
        try:
            track_trial = core("labrig.track.pipeline", "track_trial", "tracking")
            write_tracking_run = core("labrig.store.trial", "write_tracking_run", "storing the tracking run")
            TrackParams = core("labrig.track.params", "TrackParams", "tracking parameters")
            params = TrackParams.from_config(app.config.tracking)     # rig.toml [tracking] -> tracker names
            run = track_trial(path, str(init_path(path)), method=self.method, params=params,
                              progress=lambda d, t: self.post_message(self.Progressed(d, t)),
                              cancel=cancel.is_set)
            name = write_tracking_run(path, run)
            result = (name, run)
        except Exception as exc:
            self.fail(exc, f"tracking {Path(path).name}")
        app.call_from_thread(self._tracked, path, result)

    def on_track_screen_progressed(self, msg: Progressed) -> None:
        self.query_one("#trackbar", ProgressBar).update(total=max(msg.total, 1), progress=msg.done)
        self.query_one("#trackphase", Static).update(f"tracking: frame {msg.done}/{msg.total}")

    def _tracked(self, path: str, result) -> None:
        self._cancel = None
        if result is None:
            self.query_one("#trackphase", Static).update("tracking failed (see the error)")
        else:
            name, run = result
            self.query_one("#trackphase", Static).update(f"{Path(path).name}: saved {name}")
            self.query_one("#tracksummary", Static).update(run_summary(run, camera_sides(self.app.config, run)))
            self.app.review_trial = Path(path)
        self.action_reload()


def camera_sides(config, run) -> list[str]:
    """The side of each camera of ``run``, from the rig config (by name), else labrig's default order."""
    by_name = {c.name: c.side for c in config.cameras}
    names = run.camera_names or [c.name for c in config.cameras][:run.n_cameras]
    return [by_name.get(n, DEFAULT_CAMERA_SIDES[i % len(DEFAULT_CAMERA_SIDES)]) for i, n in enumerate(names)]
