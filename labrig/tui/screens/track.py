"""Track screen: the session's trials and their tracking status; track, cancel, attach, export, the summary.

Every worker is one call to a use case: labrig.track.service.track_and_store
(progress callback -> messages, cancel through a threading.Event; the run is
stored as a new run, never over an older one), .latest_run and .summarize
for the highlighted trial, labrig.calibrate.service.attach_to_trial, and the
export dialog (labrig.export.service). The initial paw positions are the
trial's init file (track.service.init_path), placed on the Review screen;
without one, ``t`` starts from the automatic start and, when it is unsure of a
paw, says which to place on Review (the sure ones are placed already).
Columns are shown by importance (trial with its rig, status/problems,
tracking first); the rest are dropped first when the terminal is narrow.
"""
from __future__ import annotations

import threading
import time
from pathlib import Path

from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.message import Message
from textual.widgets import DataTable, Input, ProgressBar, Static

from labrig.calibrate import service as calibration
from labrig.store.catalogue import catalogue
from labrig.track import service as tracking
from labrig.service.status import with_status
from labrig.tui.screens.calibrate import current_calibration
from labrig.tui.screens.base import AreaScreen
from labrig.tui.widgets.eta import eta_text
from labrig.tui.widgets.export import ExportDialog

# (key, title, width): in order of importance; the last ones go first when the table is narrow
COLUMNS = [("trial", "trial", 18), ("status", "status / problems", 22), ("tracking", "tracking", 12),
           ("frames", "frames", 6), ("init", "init", 4), ("calibration", "cal", 3), ("subject", "subject", 10),
           ("session", "session", 10)]


def columns_for(width: int) -> list[tuple[str, str, int]]:
    """The columns that fit in ``width`` cells, most important first (at least the first three)."""
    out, used = [], 0
    for i, (key, title, w) in enumerate(COLUMNS):
        need = w + 2                       # DataTable pads each cell by one on each side
        if i >= 3 and used + need > width:
            break
        out.append((key, title, w))
        used += need
    return out


def trial_label(row) -> str:
    """'simrig-001': the trial with its rig, so trials of two rigs never read the same."""
    return f"{row.rig}-{row.trial}" if str(row.rig) else str(row.trial)


class TrackScreen(AreaScreen):
    AREA = "Track"
    AUTO_FOCUS = "#trials"
    BINDINGS = [Binding("t", "track", "Track"), Binding("c", "cancel", "Cancel"),
                Binding("e", "export", "Export"), Binding("k", "attach", "Attach cal"),
                Binding("v", "review", "Review"), Binding("m", "method", "Method", show=False),
                Binding("r", "reload", "Reload", show=False),
                Binding("slash", "filter", "Filter", key_display="/", show=False)]
    DEFAULT_CSS = """
    TrackScreen #trials { height: 1fr; }
    TrackScreen #trackfilter { height: 1; border: none; padding: 0 1; }
    TrackScreen #trackphase { height: auto; padding: 0 1; }
    TrackScreen ProgressBar { padding: 0 1; }
    TrackScreen #summarybox { height: auto; max-height: 6; }
    TrackScreen #tracksummary { height: auto; padding: 0 1; }
    """

    class Progressed(Message):
        def __init__(self, done: int, total: int) -> None:
            super().__init__()
            self.done, self.total = done, total

    def body(self) -> ComposeResult:
        yield Input(placeholder="/ filter: subject, session or trial name", id="trackfilter")
        yield DataTable(id="trials", cursor_type="row", zebra_stripes=True)
        yield Static(f"select a trial, t tracks it · {current_calibration(self.app)[1]}", id="trackphase")
        yield ProgressBar(id="trackbar", total=100, show_eta=False)
        with VerticalScroll(id="summarybox"):
            yield Static("", id="tracksummary")

    def on_mount(self) -> None:
        self._cancel: threading.Event | None = None
        self._wait: dict | None = None
        self.methods = list(tracking.METHODS)
        self.method = self.methods[0]
        self.paths: list[str] = []
        self._df = None
        self._columns: list = []
        self.set_interval(0.25, self._tick)
        self.action_reload()
        self.set_interval(5.0, self._live)      # the lab worker's progress, live, for the whole store

    def _live(self) -> None:
        listing = any(w.group == "track-list" and w.is_running for w in self.workers)
        if self._cancel is None and self.is_current and not listing:
            self.list_worker()

    def check_action(self, action: str, parameters) -> bool | None:
        if action == "cancel":
            return getattr(self, "_cancel", None) is not None       # in the footer only while tracking
        return True

    def on_resize(self, event) -> None:
        if [c[0] for c in columns_for(self.size.width)] != [c[0] for c in self._columns]:
            self._listed(self._df)

    def on_screen_resume(self) -> None:
        if self._cancel is None:
            self.action_reload()

    def action_reload(self) -> None:
        self.list_worker()

    @work(thread=True, exclusive=True, group="track-list", exit_on_error=False)
    def list_worker(self) -> None:
        try:
            df = catalogue(self.app.data_dir) if Path(self.app.data_dir).exists() else None
            if df is not None:      # + the lab service's state of each trial (queued, running on HOST, done...)
                df = with_status(df, self.app.data_dir, table=True)
        except Exception as exc:
            self.fail(exc, "listing the trials")
            return
        self.app.call_from_thread(self._listed, df)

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
        self._columns = columns_for(self.size.width or 80)
        table.clear(columns=True)
        for key, title, width in self._columns:
            table.add_column(title, key=key, width=width)
        self.paths = []
        if df is None or len(df) == 0:
            self.query_one("#trackphase", Static).update(
                f"no trials in {self.app.data_dir}: record one (2) · {current_calibration(self.app)[1]}")
            return
        words = self.query_one("#trackfilter", Input).value.lower().split()
        for row in df.itertuples():
            hay = f"{row.trial} {row.subject} {row.session} {row.rig}".lower()
            if not all(w in hay for w in words):                  # every word must match somewhere
                continue
            self.paths.append(row.path)
            problems = str(row.problems)
            cells = {"trial": trial_label(row),
                     "status": Text(problems, "bold red") if problems else Text("ok", "green"),
                     "tracking": str(getattr(row, "state", "") or row.tracking), "frames": str(row.frames),
                     "init": "yes" if tracking.init_path(row.path).exists() else "no",
                     "calibration": str(row.calibration), "subject": str(row.subject),
                     "session": str(row.session)}
            table.add_row(*(cells[k] for k, _, _ in self._columns), key=row.path)
        if keep is not None and 0 <= keep < len(self.paths):
            table.move_cursor(row=keep)
        phase = self.query_one("#trackphase", Static)
        if not self.paths:
            phase.update(f"no trial matches {' '.join(words)!r} (of {len(df)}); edit the filter (/)")
            self._no_match = True
        elif getattr(self, "_no_match", False) or "no trials in" in str(phase.render()):
            phase.update(f"{len(self.paths)} trial(s): t tracks the selected one, e exports it · "
                         f"{current_calibration(self.app)[1]}")
            self._no_match = False

    def selected(self) -> str | None:
        table = self.query_one("#trials", DataTable)
        if not self.paths or table.cursor_row is None or not 0 <= table.cursor_row < len(self.paths):
            return None
        return self.paths[table.cursor_row]

    def _row(self, path: str):
        df = self._df
        if df is None:
            return None
        hit = df[df.path == path]
        return None if hit.empty else next(hit.itertuples())

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        self.action_track()

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        path = self.selected()
        if path is not None and self._cancel is None:
            self.summary_worker(path)

    @work(thread=True, exclusive=True, group="track-summary", exit_on_error=False)
    def summary_worker(self, path: str) -> None:
        """Show the latest run's summary of the highlighted trial (its problems first)."""
        row = self._row(path)
        head = f"{Path(path).name}: {row.problems}\n" if row is not None and str(row.problems) else ""
        try:
            latest = tracking.latest_run(path)
            text = head + (f"{Path(path).name}: not tracked yet" if latest is None else self._summary(latest))
        except Exception as exc:          # an unreadable file shows as such, not as a dialog per keypress
            text = head + f"{Path(path).name}: cannot read its tracking runs: {exc}"
        self.app.call_from_thread(self.query_one("#tracksummary", Static).update, Text(text))

    def _summary(self, stored) -> str:
        summary = tracking.summarize(stored.run, tracking.camera_sides(self.app.config, stored.run))
        return f"{stored.name} ({stored.run.method}): {summary.format()}"

    def action_method(self) -> None:
        """Cycle the tracking method (full = 3D Kalman + splines, the paper's; slic3d; slic2d)."""
        self.method = self.methods[(self.methods.index(self.method) + 1) % len(self.methods)]
        self.query_one("#trackphase", Static).update(f"method: {self.method} (t tracks the selected trial)")

    def action_attach(self) -> None:
        """Attach the calibration accepted on the Calibrate screen (else the config's) to the selected trial."""
        path = self.selected()
        if path is None or self._cancel is not None:
            return
        self.attach_worker(path, getattr(self.app, "saved_calibration", None) or self.app.config.calibration)

    @work(thread=True, exclusive=True, group="track", exit_on_error=False)
    def attach_worker(self, path: str, source) -> None:
        try:
            calibration.attach_to_trial(path, source)
        except Exception as exc:
            self.fail(exc, f"attaching a calibration to {Path(path).name}")
            return
        self.app.call_from_thread(self._phase, f"{Path(path).name}: calibration {source} attached")
        self.app.call_from_thread(self.action_reload)

    def action_export(self) -> None:
        """Export the selected trial's latest run in the formats of ``labrig export``."""
        path = self.selected()
        if path is None:
            self._phase("select a tracked trial to export (arrows), then e")
            return
        row = self._row(path)
        if row is not None and str(row.tracking) == "untracked":
            self._phase(f"{Path(path).name} has no tracking run to export: t tracks it first")
            return
        self.app.push_screen(ExportDialog(path))

    def action_review(self) -> None:
        path = self.selected()
        if path:
            self.app.review_trial = Path(path)
            self.app.action_area("review")

    # ---- tracking ----------------------------------------------------------------
    def _phase(self, text: str) -> None:
        self.query_one("#trackphase", Static).update(Text(text))

    def action_track(self) -> None:
        path = self.selected()
        if path is None or self._cancel is not None:
            return
        row = self._row(path)
        has_init = tracking.init_path(path).exists()
        if row is not None and str(row.calibration) != "yes" and (self.method != "slic2d" or not has_init):
            self._phase(f"{Path(path).name} has no calibration: press k to attach the one accepted on the "
                        "Calibrate screen (3)" + (", or m for the 2D method" if has_init else ""))
            return
        self._cancel = threading.Event()
        self.refresh_bindings()
        self._wait = {"t0": time.monotonic(), "done": 0, "total": 0, "name": Path(path).name}
        self._phase(f"tracking {Path(path).name} ({self.method}) ... c cancels")
        self.track_worker(path, self.method, self._cancel)

    def action_cancel(self) -> None:
        if self._cancel is not None:
            self._cancel.set()
            self._phase("cancelling: the frames tracked so far are kept as a run ...")

    @work(thread=True, exclusive=True, group="track", exit_on_error=False)
    def track_worker(self, path: str, method: str, cancel: threading.Event) -> None:
        stored = None
        try:
            init = tracking.init_path(path)
            if not init.exists():         # no clicks yet: the automatic start finds the paws
                init, unsure = tracking.automatic_start(path)
                if init is None:
                    self.app.call_from_thread(self._unsure, path, unsure)
                    return
            stored = tracking.track_and_store(path, init, method=method,
                                              params=tracking.tracking_params(self.app.config),
                                              progress=lambda d, t: self.post_message(self.Progressed(d, t)),
                                              cancel=cancel.is_set)
        except Exception as exc:
            self.fail(exc, f"tracking {Path(path).name}")
        self.app.call_from_thread(self._tracked, path, stored)

    def on_track_screen_progressed(self, msg: Progressed) -> None:
        self.query_one("#trackbar", ProgressBar).update(total=max(msg.total, 1), progress=msg.done)
        if self._wait is not None:
            self._wait.update(done=msg.done, total=msg.total)
        self._tick()

    def _tick(self) -> None:
        w = self._wait
        if w is None:
            return
        elapsed = time.monotonic() - w["t0"]
        what = f"frame {w['done']}/{w['total']}" if w["total"] else "loading the trial"
        stop = "cancelling" if self._cancel is not None and self._cancel.is_set() else "c cancels"
        self._phase(f"tracking {w['name']}: {what} · {eta_text(elapsed, w['done'], w['total'])} · {stop}")

    def _unsure(self, path: str, unsure: list[str]) -> None:
        self._cancel = None
        self._wait = None
        self.refresh_bindings()
        self._phase(f"{Path(path).name}: the automatic start is unsure of {', '.join(unsure)}: press v to place "
                    "them on Review (the sure paws are placed; w saves), then t")
        self.action_reload()

    def _tracked(self, path: str, stored) -> None:
        self._cancel = None
        self._wait = None
        self.refresh_bindings()
        if stored is None:
            self._phase("tracking failed (see the error)")
        else:
            summary = self._summary(stored)
            self._phase(f"{Path(path).name}: saved {stored.name} · e exports it, v reviews it")
            self.query_one("#tracksummary", Static).update(Text(summary))
            self.app.review_trial = Path(path)
        self.action_reload()
