"""Review screen: a trial's frames with the tracked paws, stepping, playing, jumping, correcting, re-tracking.

Frames are read with labrig.trial.open_trial; runs with track.service.latest_run.
Paws are drawn filled where the camera saw them itself (detected, predicted,
corrected) and hollow where the position was remapped from the other side's
camera or interpolated over a short gap. Before a trial is tracked the same clicks place the initial paw
positions (frame 0, both paws of each camera's side), written to the init
file (track.service.write_init). After tracking, a click (or enter) puts
the selected paw at the cursor as a correction; ``r`` re-tracks forward
from the first correction (track.service.retrack) in a worker, ``c``
cancels it, and ``w`` saves the result as a new tracking run. ``n`` steps
through every frame needing a look (track.service.frames_to_review: a paw
lost, remapped, predicted, scored worst, or jumping).
"""
from __future__ import annotations

import threading
import time
from pathlib import Path

from rich.text import Text
import numpy as np
from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import Input, Static

from labrig.conventions import PAWS, paw_side
from labrig.track import service as tracking
from labrig.store.tracks import STATUS, STATUS_NAMES
from labrig.store.trial import open_trial
from labrig.tui.screens.base import AreaScreen
from labrig.tui.screens.review_edit import CorrectionsMixin
from labrig.tui.widgets.eta import eta_text
from labrig.tui.widgets.graphics import image_view
from labrig.tui.widgets.image import ImageView, Marker

PAW_COLOURS = {"front_right": (255, 80, 80), "hind_right": (255, 200, 0),
               "front_left": (80, 160, 255), "hind_left": (220, 80, 255)}
PAW_SHORT = {"front_right": "FR", "hind_right": "HR", "front_left": "FL", "hind_left": "HL"}
HOLLOW = {STATUS["remapped"], STATUS["interpolated"]}


class ReviewScreen(CorrectionsMixin, AreaScreen):
    AREA = "Review"
    AUTO_FOCUS = "#frame"
    BINDINGS = [Binding("w", "save", "Save"), Binding("r", "retrack", "Re-track"),
                Binding("c", "cancel_retrack", "Cancel"),
                Binding("n", "next_problem", "Next look"),
                Binding("comma", "step(-1)", "Step", key_display=", ."),
                Binding("full_stop", "step(1)", "Step on", show=False),
                Binding("space", "play", "Play", show=False), Binding("g", "goto", "Go to frame", show=False),
                Binding("left_square_bracket", "camera(-1)", "Camera", key_display="[ ]", show=False),
                Binding("right_square_bracket", "camera(1)", show=False),
                Binding("p", "paw", "Paw", show=False), Binding("enter", "place", "Place paw", show=False),
                Binding("o", "open", "Open the selected trial", show=False)]
    DEFAULT_CSS = """
    ReviewScreen #reviewstatus { height: auto; max-height: 3; padding: 0 1; }
    ReviewScreen #runsummary { height: auto; max-height: 4; padding: 0 1; color: $text-muted; }
    ReviewScreen #goto { height: 1; border: none; display: none; }
    ReviewScreen #goto:focus { border: none; }
    ReviewScreen #goto.shown { display: block; }
    """

    def body(self) -> ComposeResult:
        yield Static("", id="reviewstatus")
        yield Static("", id="runsummary")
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
        self._wait: dict | None = None
        self._looks = None               # frames to look at of (run id, camera)
        self.app.unsaved["review"] = self.unsaved_work
        self.set_interval(0.25, self._tick)
        self.open_trial(self.app.review_trial)

    def unsaved_work(self) -> str:
        """What would be lost now ('' when nothing): for the quit question."""
        if getattr(self, "path", None) is None:
            return ""
        what = []
        if self.unsaved:
            what.append(f"a re-tracked run of {self.path.name} (w saves it)")
        elif self.corrections:
            what.append(f"{len(self.corrections)} correction(s) on {self.path.name} not re-tracked (r, then w)")
        if self.init_dirty:
            what.append(f"initial paw positions of {self.path.name} (w writes the init file)")
        return "; ".join(what)

    def check_action(self, action: str, parameters) -> bool | None:
        if action == "cancel_retrack":
            return getattr(self, "_cancel", None) is not None      # in the footer only while re-tracking
        return True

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
        self.app.unsaved.pop("review", None)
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
            self.reader = open_trial(self.path)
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
            if self.reader is not None:
                self.reader.close()
            self.reader = open_trial(path)
            latest = tracking.latest_run(path)
            self.run = latest.run if latest is not None else None
            self.run_name = latest.name if latest is not None else ""
        except Exception as exc:
            self.reader = None
            self.app.show_error(exc, f"opening {path}")
            return
        self.path = Path(path)
        self.unsaved = False
        self.corrections = {}
        self.init, self.init_dirty = {}, False
        try:
            self.init = tracking.read_init(path, self.reader)
        except Exception as exc:
            self.app.show_error(exc, f"reading {tracking.init_path(path).name}")
        self.frame = min(self.frame, self.reader.n_frames - 1)
        self.cam = min(self.cam, len(self.reader.cameras) - 1)
        self._side_paw()
        self.show_summary()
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
        """Frames of this camera needing a look (track.service.frames_to_review), cached per run."""
        key = (id(self.run), self.cam)
        if self._looks is None or self._looks[0] != key:
            self._looks = (key, tracking.frames_to_review(self.run, self.cam, self.side_paws()))
        return self._looks[1]

    def action_next_problem(self) -> None:
        if self.run is None:
            self.status("n steps through the frames to look at once the trial is tracked (Track screen, t)")
            return
        frames = self.problem_frames()
        later = frames[frames > self.frame]
        if later.size:
            self.frame = int(later[0])
            self.show()
            self.status(f"frame {self.frame}: {np.searchsorted(frames, self.frame) + 1} of {frames.size} to look "
                        f"at in {self.reader.camera_names[self.cam]} ({self.why(self.frame)}) · n next")
        elif frames.size:
            self.status(f"no frame to look at after {self.frame} in this camera ({frames.size} before it; "
                        "g 0 goes back to the start, [ ] another camera)")
        else:
            self.status("no frame to look at in this camera: no paw lost, remapped, predicted, low-scored or jumping")

    def why(self, frame: int) -> str:
        """Why ``frame`` needs a look: the statuses of this camera's paws that are not plain detections."""
        parts = []
        for p in self.side_paws():
            st = STATUS_NAMES[int(self.run.status[frame, self.cam, p])]
            if st not in ("detected", "corrected"):
                parts.append(f"{PAW_SHORT[PAWS[p]]} {st}")
        return ", ".join(parts) or "low score or a jump"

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
        self.query_one("#reviewstatus", Static).update(Text(text))

    def show_summary(self, prefix: str = "") -> None:
        """The run's summary line (stays until the run changes): counts by status, frames to look at."""
        if self.run is None or self.reader is None:
            self.query_one("#runsummary", Static).update("")
            return
        summary = tracking.summarize(self.run, [c.side for c in self.reader.cameras])
        name = self.run_name + (" + re-track (unsaved, w saves)" if self.unsaved else "")
        self.query_one("#runsummary", Static).update(Text(f"{prefix}{name}: {summary.format()}"))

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

    def _tick(self) -> None:
        w = self._wait
        if w is not None:
            elapsed = time.monotonic() - w["t0"]
            self.status(f"{w['what']}: frame {w['done']}/{w['total']} · "
                        f"{eta_text(elapsed, w['done'], w['total'])}" + (" · c cancels" if w["cancel"] else ""))
