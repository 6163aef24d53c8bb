"""Review screen: a trial's frames with the tracked paws, stepping, playing, jumping, correcting, re-tracking.

Frames are read with labrig.store.trial.open_trial; runs with read_tracking_run.
Paws are drawn filled where the camera saw them itself (detected, predicted,
corrected) and hollow where the position was remapped from the other side's
camera or interpolated over a short gap. Before a trial is tracked the same clicks place the initial paw
positions (frame 0, both paws of each camera's side), written to the init
file with labrig.track.init.write_points. After tracking, a click (or enter)
puts the selected paw at the cursor as a correction; ``r`` re-tracks forward
from the first correction (track_trial with from_run/from_frame) in a
worker, and ``w`` saves the result as a new tracking run.
"""
from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import Input, Static

from labrig.conventions import PAWS, paw_side
from labrig.store.tracks import STATUS, STATUS_NAMES
from labrig.tui.core import core
from labrig.tui.screens.base import AreaScreen
from labrig.tui.screens.review_edit import CorrectionsMixin
from labrig.tui.screens.track import init_path
from labrig.tui.widgets.graphics import image_view
from labrig.tui.widgets.image import ImageView, Marker

PAW_COLOURS = {"front_right": (255, 80, 80), "hind_right": (255, 200, 0),
               "front_left": (80, 160, 255), "hind_left": (220, 80, 255)}
PAW_SHORT = {"front_right": "FR", "hind_right": "HR", "front_left": "FL", "hind_left": "HL"}
HOLLOW = {STATUS["remapped"], STATUS["interpolated"]}


class ReviewScreen(CorrectionsMixin, AreaScreen):
    AREA = "Review"
    AUTO_FOCUS = "#frame"
    BINDINGS = [Binding("comma", "step(-1)", "Step", key_display=", ."),
                Binding("full_stop", "step(1)", "Next", show=False),
                Binding("space", "play", "Play"), Binding("g", "goto", "Go to"),
                Binding("n", "next_problem", "Lost"),
                Binding("left_square_bracket", "camera(-1)", "Cam", key_display="[ ]"),
                Binding("right_square_bracket", "camera(1)", show=False),
                Binding("p", "paw", "Paw"), Binding("enter", "place", "Place", show=False),
                Binding("r", "retrack", "Re-track"), Binding("w", "save", "Save"),
                Binding("o", "open", "Open", show=False)]
    DEFAULT_CSS = """
    ReviewScreen #reviewstatus { height: 2; padding: 0 1; }
    ReviewScreen #goto { height: 1; border: none; display: none; }
    ReviewScreen #goto:focus { border: none; }
    ReviewScreen #goto.shown { display: block; }
    """

    def body(self) -> ComposeResult:
        yield Static("", id="reviewstatus")
        yield Input(placeholder="frame number, enter to jump", id="goto", type="integer")
        yield image_view(self.app, id="frame")

    def on_mount(self) -> None:
        self.path: Path | None = None
        self.reader = None
        self.run = None                 # TrackingRun shown (saved, or re-tracked and not yet saved)
        self.run_name = ""
        self.unsaved = False
        self.frame = 0
        self.cam = 0
        self.paw = 0
        self.init: dict = {}            # {(frame, cam, paw): (x, y)} initial positions (before a run)
        self.init_dirty = False         # init changed since the init file was written
        self.corrections: dict = {}     # {(frame, cam, paw): (x, y)}
        self._playing = None
        self._cancel: threading.Event | None = None
        self.open_trial(self.app.review_trial)

    def on_screen_resume(self) -> None:
        if self.app.review_trial is not None and Path(self.app.review_trial) != self.path:
            self.open_trial(self.app.review_trial)
        elif self.path is not None and (self.unsaved or self.corrections or self.init_dirty):
            self.reopen()                 # keep unsaved work shown
            self.show()
        elif self.path is not None:
            self.open_trial(self.path)    # pick up runs made on the Track screen

    def on_screen_suspend(self) -> None:
        self.close_reader()           # other screens write to the trial file (HDF5 refuses while it is open)

    def on_unmount(self) -> None:
        self.close_reader()

    def close_reader(self) -> None:
        if self._playing is not None:
            self.action_play()
        reader, self.reader = self.reader, None
        if reader is not None:
            reader.close()

    def reopen(self) -> None:
        """Reopen the trial after a write, keeping the run, frame and corrections shown."""
        try:
            self.reader = core("labrig.store.trial", "open_trial", "reviewing")(self.path)
        except Exception as exc:
            self.app.show_error(exc, f"reopening {self.path}")

    # ---- loading ---------------------------------------------------------------------
    def action_open(self) -> None:
        self.open_trial(self.app.review_trial)

    def open_trial(self, path) -> None:
        if path is None:
            self.status("no trial selected: record one (2) or pick one on the Track screen (4, v)")
            self.query_one("#frame", ImageView).caption = "no trial"
            return
        try:
            open_trial = core("labrig.store.trial", "open_trial", "reviewing")
            list_runs = core("labrig.store.trial", "list_tracking_runs", "reviewing")
            read_run = core("labrig.store.trial", "read_tracking_run", "reviewing")
            if self.reader is not None:
                self.reader.close()
            self.reader = open_trial(path)
            runs = list_runs(path)
            self.run = read_run(path) if runs else None
            self.run_name = runs[-1] if runs else ""
        except Exception as exc:
            self.reader = None
            self.app.show_error(exc, f"opening {path}")
            return
        self.path = Path(path)
        self.unsaved = False
        self.corrections = {}
        self.init, self.init_dirty = {}, False
        ip = init_path(path)
        if ip.exists():
            try:
                read_points = core("labrig.track.init", "read_points", "reading the init file")
                r = self.reader
                pts = read_points(str(ip), r.camera_names, [c.side for c in r.cameras],
                                  (r.cameras[0].width, r.cameras[0].height), r.n_frames)
                self.init = dict(pts.rows)
            except Exception as exc:
                self.app.show_error(exc, f"reading {ip}")
        self.frame = min(self.frame, self.reader.n_frames - 1)
        self.cam = min(self.cam, len(self.reader.cameras) - 1)
        self._side_paw()
        self.show()

    # ---- navigation ------------------------------------------------------------------
    def action_step(self, step: int) -> None:
        if self.reader is not None:
            self.frame = int(np.clip(self.frame + step, 0, self.reader.n_frames - 1))
            self.show()

    def action_play(self) -> None:
        if self._playing is not None:
            self._playing.stop()
            self._playing = None
        elif self.reader is not None:
            self._playing = self.set_interval(0.1, self._tick)

    def _tick(self) -> None:
        if self.reader is None or self.frame >= self.reader.n_frames - 1:
            self.action_play()
        else:
            self.action_step(1)

    def action_goto(self) -> None:
        box = self.query_one("#goto", Input)
        box.add_class("shown")
        box.value = ""
        box.focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        box = self.query_one("#goto", Input)
        box.remove_class("shown")
        self.query_one("#frame", ImageView).focus()
        if event.value.strip() and self.reader is not None:
            self.frame = int(np.clip(int(event.value), 0, self.reader.n_frames - 1))
            self.show()

    def problem_frames(self) -> np.ndarray:
        """Frames where a paw of this camera's side is lost, or scores worst 5% (higher = worse)."""
        run = self.run
        paws = self.side_paws()
        st = run.status[:, self.cam, paws]
        sc = run.score[:, self.cam, paws]
        finite = sc[np.isfinite(sc)]
        bad = (st == STATUS["lost"]).any(axis=1)
        if finite.size:
            bad |= np.nan_to_num(sc, nan=-np.inf).max(axis=1) > np.percentile(finite, 95)
        return np.flatnonzero(bad)

    def action_next_problem(self) -> None:
        if self.run is None:
            return
        frames = self.problem_frames()
        later = frames[frames > self.frame]
        if later.size:
            self.frame = int(later[0])
            self.show()
        else:
            self.status("no lost or low-score frame after this one")

    def action_camera(self, step: int) -> None:
        if self.reader is not None:
            self.cam = (self.cam + step) % len(self.reader.cameras)
            self._side_paw()
            self.show()

    def side_paws(self) -> list[int]:
        side = self.reader.cameras[self.cam].side
        return [i for i, p in enumerate(PAWS) if paw_side(p) == side]

    def _side_paw(self) -> None:
        if self.reader is not None and self.paw not in self.side_paws():
            self.paw = self.side_paws()[0]

    def action_paw(self) -> None:
        if self.reader is not None:
            paws = self.side_paws()
            self.paw = paws[(paws.index(self.paw) + 1) % len(paws)] if self.paw in paws else paws[0]
            self.show()

    # ---- display ------------------------------------------------------------------------
    def status(self, text: str) -> None:
        self.query_one("#reviewstatus", Static).update(text)

    def show(self, keep_status: bool = False) -> None:
        view = self.query_one("#frame", ImageView)
        r = self.reader
        if r is None:
            return
        name = r.camera_names[self.cam]
        missing = bool(r.missing(self.cam)[self.frame])
        view.set_image(np.zeros((r.cameras[self.cam].height, r.cameras[self.cam].width, 3), np.uint8)
                       if missing else r.rgb(self.cam, self.frame))
        marks = []
        if self.run is not None and self.cam < self.run.n_cameras and self.frame < self.run.n_frames:
            for p, paw in enumerate(PAWS):
                x, y = self.run.xy[self.frame, self.cam, p]
                if np.isfinite(x):
                    st = int(self.run.status[self.frame, self.cam, p])
                    marks.append(Marker(x, y, PAW_COLOURS[paw], st not in HOLLOW, PAW_SHORT[paw]))
        for source in (self.init, self.corrections):
            for (f, c, p), (x, y) in source.items():
                if f == self.frame and c == self.cam:
                    marks.append(Marker(x, y, (255, 255, 255), True, PAW_SHORT[PAWS[p]] + "*"))
        view.set_markers(marks)
        view.caption = f"{name} frame {self.frame}/{r.n_frames - 1}" + (" MISSING" if missing else "")
        if keep_status:
            return
        paw = PAWS[self.paw]
        if self.run is None:
            n = len(self.init)
            need = sum(len([p for p in PAWS if paw_side(p) == c.side]) for c in r.cameras)
            self.status(f"{self.path.name}: not tracked · place {paw} in {name} (click/enter; p paw, "
                        f"[ ] camera) · {n}/{need} placed · w saves the init file")
        else:
            states = ", ".join(f"{PAW_SHORT[PAWS[p]]}:{STATUS_NAMES[int(self.run.status[self.frame, self.cam, p])]}"
                               for p in self.side_paws())
            self.status(f"{self.path.name} {self.run_name}{' (unsaved)' if self.unsaved else ''} · {states} · "
                        f"paw {PAW_SHORT[paw]} · {len(self.corrections)} correction(s) · r re-track, w save")
