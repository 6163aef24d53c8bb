"""Calibrate screen: each camera's Lego-object image, detected balls, naming 6, snap, fit, residuals, save.

The work is labrig.calibrate's (find the balls, name the rest from the six or more the user
named, fit, save); the screen keeps the user's marks (seeds, (C, M, 2) px, NaN = unnamed)
and shows results (the fit's table: labrig.tui.widgets.residuals).
Images come from a folder of ``<camera>.png`` files when one is given
(``labrig sim -o DIR`` writes such files), else from the open rig: the
simulator's Lego-object images, or one software-triggered frame per real
camera of the object in place.
"""
from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np
from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.widgets import Button, Input, Static

from labrig.calibrate import service as calibration
from labrig.config import set_calibration_in_file
from labrig.tui.naming import MarkerNames, reach
from labrig.tui.screens.base import AreaScreen
from labrig.tui.widgets.graphics import image_view
from labrig.tui.widgets.image import ImageView, Marker
from labrig.tui.widgets.eta import Wait
from labrig.tui.widgets.objectmap import object_map
from labrig.tui.widgets.residuals import ResidualTable

NEED = 6


class CalibrateScreen(AreaScreen):
    AREA = "Calibrate"
    AUTO_FOCUS = "#calimg"
    BINDINGS = [Binding("left_square_bracket", "camera(-1)", "Cam", key_display="[ ]"),
                Binding("right_square_bracket", "camera(1)", show=False),
                Binding("n", "marker(1)", "Id", key_display="n/b"), Binding("b", "marker(-1)", show=False),
                Binding("enter", "name", "Name"), Binding("delete,backspace", "unname", "Unname", show=False),
                Binding("s", "snap", "Snap"), Binding("f", "fit", "Fit"), Binding("a", "accept", "Save"),
                Binding("A", "accept(True)", "Save anyway", show=False),
                Binding("o", "load", "Load", show=False)]
    DEFAULT_CSS = """
    CalibrateScreen #calstatus { height: auto; max-height: 3; padding: 0 1; }
    CalibrateScreen #calsource { height: 1; }
    CalibrateScreen #calsource Input { width: 1fr; height: 1; border: none; padding: 0 1; }
    CalibrateScreen #calsource Input:focus { border: none; background: $boost; }
    CalibrateScreen #calsource Button { height: 1; border: none; min-width: 8; }
    CalibrateScreen #residuals { height: 6; }
    CalibrateScreen #calmap { height: auto; max-height: 9; padding: 0 1; }
    """

    def body(self) -> ComposeResult:
        with Horizontal(id="calsource"):
            yield Input(placeholder="folder with <camera>.png images (blank: grab from the open rig)", id="caldir")
            yield Button("Load o", id="load")
        yield Static("", id="calstatus")
        yield Static("", id="calmap")
        yield image_view(self.app, id="calimg")
        yield ResidualTable(id="residuals", cursor_type="row")

    def on_mount(self) -> None:
        self.names = list(self.app.config.camera_names)
        self.sides = [getattr(c, "side", "right") for c in self.app.config.cameras]
        self.cam = 0
        self.marker = 0
        self.images: dict[str, np.ndarray] = {}     # prepared RGB per camera
        self.dets: dict[str, np.ndarray] = {}       # (K, 2) detected ball centres per camera
        self.obj: np.ndarray | None = None          # (M, 3) mm
        self.names_of: MarkerNames | None = None    # the user's names: seeds (C, M, 2) px, NaN = not named
        self.snapped: dict[str, tuple[np.ndarray, list[str]]] = {}
        self._found: dict[str, tuple] = {}          # name: (seeds, uv, status) of its last snap, reused by the fit
        self.result = None                          # (RigCalibration, [CameraFit], images)
        self.gates = None                           # [labrig.calibrate.gates.Gate] of the fit
        self.predicted: dict[str, np.ndarray] = {}  # (M, 2) every marker predicted once >= 6 are named
        self.wait = Wait()                          # loading / snapping / fitting / saving, with elapsed time
        self.set_interval(0.25, self._tick)
        self.show()

    # ---- loading ---------------------------------------------------------------
    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "load":
            self.action_load()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self.action_load()

    def action_load(self) -> None:
        folder = self.query_one("#caldir", Input).value.strip()
        self.busy("loading calibration images" + (f" from {folder}" if folder else ""))
        self.load_worker(folder)

    @work(thread=True, exclusive=True, group="calibrate", exit_on_error=False)
    def load_worker(self, folder: str) -> None:
        try:
            got = calibration.calibration_images(self.app.config, self.app.rig, folder)
        except Exception as exc:
            self.fail(exc, "loading calibration images")
            self.app.call_from_thread(self.done, "no calibration images")
            return
        self.app.call_from_thread(self._loaded, got.images, got.dets, got.obj)

    def _loaded(self, images, dets, obj) -> None:
        self.wait.stop()
        self.images, self.dets, self.obj = images, dets, obj
        self.names_of = MarkerNames(len(self.names), len(obj))
        self.snapped, self._found, self.result = {}, {}, None
        self.marker = 0
        self.query_one("#calimg", ImageView).set_image(images[self.names[self.cam]], keep_view=False)
        self.query_one("#calimg", ImageView).focus()
        self.show()

    # ---- naming ------------------------------------------------------------------
    def action_camera(self, step: int) -> None:
        self.cam = (self.cam + step) % len(self.names)
        if self.images:
            self.query_one("#calimg", ImageView).set_image(self.images[self.names[self.cam]], keep_view=False)
        self.show()

    def action_marker(self, step: int) -> None:
        if self.obj is not None:
            self.marker = (self.marker + step) % len(self.obj)
            self.show()

    def on_image_view_clicked(self, event: ImageView.Clicked) -> None:
        self.action_name()

    def action_name(self) -> None:
        """Name the detected ball nearest the cursor (or the cursor itself) as the current marker id."""
        view = self.query_one("#calimg", ImageView)
        if self.names_of is None or view.cursor is None:
            return
        dets = self.dets.get(self.names[self.cam], np.zeros((0, 2)))
        self.marker = self.names_of.name(self.cam, self.marker, *view.cursor, dets, reach(view.viewport.scale))
        self.changed()
        self.show()

    def action_unname(self) -> None:
        """Unname the ball under the cursor (else the current id)."""
        if self.names_of is None:
            return
        view = self.query_one("#calimg", ImageView)
        self.marker = self.names_of.unname(self.cam, self.marker, view.cursor, reach(view.viewport.scale))
        self.changed()
        self.show(f"unnamed marker {self.marker + 1}")

    def changed(self) -> None:
        """This camera's names changed: its snap and the fit are out of date; predict again."""
        self.snapped.pop(self.names[self.cam], None)
        self.result = None
        self.predict()

    def predict(self) -> None:
        """Once >= 6 are named in this camera: every marker's predicted position (pinhole fit)."""
        name = self.names[self.cam]
        self.predicted.pop(name, None)
        if self.named(self.cam) < NEED:
            return
        try:
            img = self.images[name]
            self.predicted[name] = calibration.predict_markers(self.obj, self.seeds[self.cam],
                                                               (img.shape[1], img.shape[0]))
        except Exception as exc:            # a degenerate set of names: say so, keep naming
            self.set_status(f"{name}: cannot predict from these names yet ({exc})")

    def named(self, cam: int) -> int:
        return 0 if self.names_of is None else self.names_of.count(cam)

    @property
    def seeds(self) -> np.ndarray | None:
        return None if self.names_of is None else self.names_of.seeds

    # ---- snap, fit, save ------------------------------------------------------------
    def action_snap(self) -> None:
        name = self.names[self.cam]
        if self.seeds is None or self.named(self.cam) < NEED:
            self.set_status(f"{name}: name at least {NEED} markers first ({self.named(self.cam)} named)")
            return
        self.busy(f"{name}: finding the other markers")
        self.snap_worker(self.cam, self.seeds[self.cam].copy())

    @work(thread=True, exclusive=True, group="calibrate", exit_on_error=False)
    def snap_worker(self, cam: int, seeds: np.ndarray) -> None:
        name = self.names[cam]
        try:
            find_markers = calibration.find_markers
            uv, status = find_markers(self.images[name], self.obj, seeds)
        except Exception as exc:
            self.fail(exc, f"snapping the markers of {name}")
            self.app.call_from_thread(self.done, f"{name}: snapping failed")
            return
        self.app.call_from_thread(self._snapped, name, np.asarray(uv, float), list(status), seeds)

    def _snapped(self, name, uv, status, seeds) -> None:
        self.snapped[name] = (uv, status)
        self._found[name] = (seeds, uv, status)     # the fit reuses it while this camera's seeds stay the same
        self.done()

    def action_fit(self) -> None:
        if self.seeds is None:
            self.set_status("load the calibration images first (o)")
            return
        short = [n for c, n in enumerate(self.names) if self.named(c) < NEED]
        if short:
            self.set_status(f"name at least {NEED} markers in: {', '.join(short)}")
            return
        self.busy("fitting the calibration")
        found = {n: (uv, status) for c, n in enumerate(self.names) if n in self._found
                 for seeds, uv, status in [self._found[n]] if np.array_equal(seeds, self.seeds[c], equal_nan=True)}
        self.fit_worker(self.seeds.copy(), found)

    @work(thread=True, exclusive=True, group="calibrate", exit_on_error=False)
    def fit_worker(self, seeds, found=None) -> None:
        try:
            calibrate_images = calibration.calibrate_images
            images = {n: self.images[n] for n in self.names}
            result = calibrate_images(images, self.obj, seeds, bayer=None, source="labrig tui", found=found)
        except Exception as exc:
            self.fail(exc, "fitting the calibration")
            self.app.call_from_thread(self.done, "fit failed")
            return
        self.app.call_from_thread(self._fitted, result)

    def _fitted(self, result) -> None:
        self.wait.stop()
        self.result = result
        cal, fits, _ = result
        self.gates = calibration.rig_gates(fits, cal.image_size)
        for f in fits:
            self.snapped[f.name] = (np.asarray(f.uv, float), list(f.status))
        self.query_one("#residuals", ResidualTable).show_fit(fits, self.gates)
        bad = [g.camera for g in self.gates if not g.ok]
        self.show("fitted: every camera passes its gates; a saves the calibration" if not bad else
                  f"fitted: {', '.join(bad)} FAIL the quality gates (red): re-name and fit again, "
                  "or A saves anyway (the override is stored)")

    def action_accept(self, anyway: bool = False) -> None:
        if self.result is None:
            self.set_status("fit first (f)")
            return
        bad = [g for g in (self.gates or []) if not g.ok]
        if bad and not anyway:
            self.set_status(f"not saved: {', '.join(g.camera for g in bad)} fail the quality gates "
                            "(red in the table); A saves anyway with the override stored")
            return
        cal = self.result[0]
        cal.gates = [g.to_dict() for g in self.gates or []]
        cal.override = ("accepted in labrig tui despite: " + " | ".join(g.line() for g in bad)) if bad else ""
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        self.busy("saving the calibration")
        self.save_worker(self.app.data_dir / "calibration" / stamp)

    @work(thread=True, exclusive=True, group="calibrate", exit_on_error=False)
    def save_worker(self, caldir: Path) -> None:
        try:
            save_caldir = calibration.save_caldir
            cal, fits, images = self.result
            path = save_caldir(caldir, cal, fits, images)
        except Exception as exc:
            self.fail(exc, "saving the calibration")
            self.app.call_from_thread(self.done, "not saved (see the error)")
            return
        self.app.saved_calibration = Path(path)
        note = remember_calibration(self.app, Path(path))
        self.app.call_from_thread(self.done, f"saved {path}; {note}")

    # ---- display -------------------------------------------------------------------
    def set_status(self, text: str) -> None:
        """The status line (while a wait runs, its elapsed time is shown there instead)."""
        if not self.wait.running:
            self.query_one("#calstatus", Static).update(Text(text))

    def done(self, text: str = "") -> None:
        """A wait ended (its result, or its failure, in *text*; else the screen's status)."""
        self.wait.stop()
        if text:
            self.set_status(text)
        else:
            self.show()

    def busy(self, label: str) -> None:
        self.query_one("#calstatus", Static).update(Text(self.wait.start(label)))

    def _tick(self) -> None:
        if self.wait.running:
            self.query_one("#calstatus", Static).update(Text(self.wait.text()))

    def show(self, note: str = "") -> None:
        view = self.query_one("#calimg", ImageView)
        if not self.images:
            view.caption = "no calibration images: press o to load (simulated rig or a folder)"
            view.set_image(None)
            self.set_status(note or f"o: load images · {calibration_label(self.app)}")
            return
        name = self.names[self.cam]
        marks = [Marker(x, y, (150, 150, 150), filled=False) for x, y in self.dets.get(name, [])]
        uv_status = self.snapped.get(name)
        flagged = set()
        if self.result is not None:
            flagged = {i - 1 for f in self.result[1] if f.name == name for i in f.flagged}
        if uv_status is not None:
            uv, _ = uv_status
            for i, (x, y) in enumerate(uv):
                if np.isfinite(x):
                    marks.append(Marker(x, y, (255, 60, 60) if i in flagged else (60, 220, 60), True, str(i + 1)))
        pred = self.predicted.get(name)
        if pred is not None and uv_status is None:
            for i, (x, y) in enumerate(pred):
                if np.isfinite(x) and not np.isfinite(self.seeds[self.cam, i, 0]):
                    marks.append(Marker(x, y, (80, 200, 255), False, str(i + 1)))
        for i, (x, y) in enumerate(self.seeds[self.cam]):
            if np.isfinite(x):
                marks.append(Marker(x, y, (255, 220, 0), True, str(i + 1)))
        self.query_one("#calmap", Static).update(object_map(self.obj, self.marker, self.seeds[self.cam],
                                                             self.sides[self.cam] if self.sides else "right"))
        view.set_markers(marks)
        view.caption = f"{name} ({self.cam + 1}/{len(self.names)})"
        n_snap = 0 if uv_status is None else int(np.isfinite(uv_status[0][:, 0]).sum())
        self.set_status(note or f"{name}: naming marker {self.marker + 1}/{len(self.obj)} (highlighted on the map) · "
                                f"named {self.named(self.cam)}/{NEED}+ · found {n_snap} · {calibration_label(self.app)}")


def calibration_label(app) -> str:
    """What the rig calibrates with now: the accepted calibration, else rig.toml's, else how to get one."""
    path, label = current_calibration(app)
    return label


def current_calibration(app) -> tuple[Path | None, str]:
    """(calibration directory or None, a one-line label) - also for the Track screen."""
    path = getattr(app, "saved_calibration", None) or getattr(app.config, "calibration", None)
    if path is None:
        return None, "no calibration: name 6+ markers per camera, f fits, a saves (Calibrate screen, 3)"
    return Path(path), f"calibration {Path(path).name}"


def remember_calibration(app, path: Path) -> str:
    """Store the accepted calibration in the app's config and in rig.toml (when the app has one)."""
    try:
        app.config.calibration = path
    except Exception:                              # a frozen config: the app attribute still holds it
        pass
    cfg = getattr(app, "config_path", None)
    if cfg is None:
        return "no rig.toml open: set calibration = \"%s\" in yours" % path
    set_calibration_in_file(cfg, path)
    return f"stored in {cfg}"
