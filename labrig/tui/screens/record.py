"""Record screen: trial fields (validated), frames or duration, start/stop, live progress, the summary.

The recording is labrig.acquire.service.record, run in a thread worker
with a cancel Event; its progress callback (capture, then save) becomes
messages that move the bar, and the phase line counts elapsed and remaining
time from the moment Start is pressed (arming included). The trial file is
the recorder's: whatever happens in the UI, it is closed (complete, or
incomplete with the reason), and the summary shown is read back from it.
Stopping is its own key (ctrl+x) and asks first; Escape only leaves a
field. The form is locked while a trial runs. After a trial the next trial
number is filled in.
"""
from __future__ import annotations

import re
import threading
import time

from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.message import Message
from textual.validation import ValidationResult, Validator
from textual.widgets import Button, DataTable, Input, Label, ProgressBar, Static

from labrig.acquire import service as acquisition
from labrig.errors import ConfigError
from labrig.store.trial import TrialMeta, safe_name, trial_path
from labrig.tui.screens.base import AreaScreen
from labrig.tui.widgets.confirm import ConfirmDialog
from labrig.tui.widgets.eta import eta_text

def parse_frames(text: str, rate_hz: float) -> int:
    """'1000' -> 1000 frames; '4s' / '4.5 s' -> seconds at ``rate_hz``. ConfigError when invalid."""
    t = text.strip().lower()
    m = re.fullmatch(r"(\d+(?:\.\d+)?)\s*s", t)
    if m:
        n = int(round(float(m.group(1)) * rate_hz))
    elif re.fullmatch(r"\d+", t):
        n = int(t)
    else:
        raise ConfigError(f"frames {text!r}: give a frame count (1000) or a duration in seconds (4s)")
    if n <= 0:
        raise ConfigError(f"frames {text!r}: must be at least one frame")
    return n


def next_trial(trial: str) -> str:
    """'003' -> '004', 't9' -> 't10', 'a' -> 'a-2': the next trial name, same width of digits."""
    m = re.search(r"(\d+)$", trial)
    if not m:
        return trial + "-2"
    digits = m.group(1)
    return trial[:m.start()] + str(int(digits) + 1).zfill(len(digits))


class _NameValidator(Validator):
    def __init__(self, what: str) -> None:
        super().__init__()
        self.what = what

    def validate(self, value: str) -> ValidationResult:
        try:
            safe_name(value, self.what)
        except ConfigError as exc:
            return self.failure(str(exc))
        return self.success()


class _FramesValidator(Validator):
    def __init__(self, rate_hz: float) -> None:
        super().__init__()
        self.rate_hz = rate_hz

    def validate(self, value: str) -> ValidationResult:
        try:
            parse_frames(value, self.rate_hz)
        except ConfigError as exc:
            return self.failure(str(exc))
        return self.success()


class RecordScreen(AreaScreen):
    AREA = "Record"
    AUTO_FOCUS = "#subject"
    BINDINGS = [Binding("ctrl+r", "start", "Start", priority=True),
                Binding("ctrl+x", "stop", "Stop…", key_display="^x", priority=True),
                Binding("escape", "leave_field", "Leave field", show=False)]
    DEFAULT_CSS = """
    RecordScreen .row { height: 1; margin: 0 1 0 0; }
    RecordScreen .row Label { width: 9; padding: 0 1; }
    RecordScreen .row Input { width: 1fr; height: 1; border: none; padding: 0 1; }
    RecordScreen .row Input:focus { border: none; background: $boost; }
    RecordScreen .row Input.-invalid { background: $error 30%; }
    RecordScreen .row Input:disabled { color: $text-muted; }
    RecordScreen #fields { height: auto; }
    RecordScreen #buttons { height: 1; }
    RecordScreen #buttons Button { height: 1; border: none; min-width: 10; margin: 0 1; }
    RecordScreen #problem { height: auto; color: $error; padding: 0 1; }
    RecordScreen ProgressBar { padding: 0 1; }
    RecordScreen #phase { height: auto; padding: 0 1; }
    RecordScreen #percam { height: auto; max-height: 6; }
    RecordScreen #summarybox { height: 1fr; min-height: 3; }
    RecordScreen #summary { height: auto; padding: 0 1; }
    """
    FIELDS = ("subject", "session", "trial", "note", "frames")

    class Progressed(Message):
        def __init__(self, phase: str, done: int, total: int, text: str,
                     received: tuple = (), missing: tuple = ()) -> None:
            super().__init__()
            self.phase, self.done, self.total, self.text = phase, done, total, text
            self.received, self.missing = tuple(received), tuple(missing)

    def body(self) -> ComposeResult:
        cfg = self.app.config
        rate = cfg.triggerbox.rate_hz
        today = self.app.today().isoformat()
        with Vertical(id="fields"):
            for key, label, value, validators in (
                    ("subject", "subject", "", [_NameValidator("subject")]),
                    ("session", "session", today, [_NameValidator("session")]),
                    ("trial", "trial", "001", [_NameValidator("trial")]),
                    ("note", "note", "", []),
                    ("frames", "frames", "1000", [_FramesValidator(rate)])):
                with Horizontal(classes="row"):
                    yield Label(label)
                    yield Input(value, id=key, validators=validators, valid_empty=(key == "note"),
                                placeholder={"frames": "e.g. 1000 or 4s", "subject": "type the animal's name"
                                             }.get(key, ""))
        with Horizontal(id="buttons"):
            yield Button("Start ^r", id="start", variant="success")
            yield Button("Stop ^x", id="stop", variant="error", disabled=True)
            yield Static("", id="duration")
        yield Static("", id="problem")
        yield Static("idle: fill the subject, then ctrl+r starts", id="phase")
        yield ProgressBar(id="capture", total=100, show_eta=False)
        yield DataTable(id="percam", cursor_type="none")
        with VerticalScroll(id="summarybox"):
            yield Static("", id="summary")

    def on_mount(self) -> None:
        self._cancel: threading.Event | None = None
        self._form_problem = False          # the problem line shows a form error (cleared once fixed)
        self._wait: dict | None = None      # the running trial: t0, phase, done, total, phase start
        self._latest: RecordScreen.Progressed | None = None   # the newest progress, not drawn yet
        self._stopping = False
        table = self.query_one("#percam", DataTable)
        for col in ("camera", "expected", "received", "missing", "missing pulses",):
            table.add_column(col, key=col)
        for c in self.app.config.cameras:
            table.add_row(c.name, "", "", "", "", key=c.name)
        self._update_duration()
        self.set_interval(0.25, self._tick)

    def on_input_changed(self, event: Input.Changed) -> None:
        if event.input.id == "frames":
            self._update_duration()
        if self._form_problem:                 # the error goes as soon as the form is right
            try:
                self.read_form()
            except ConfigError as exc:
                self.query_one("#problem", Static).update(str(exc))
            else:
                self.query_one("#problem", Static).update("")
                self._form_problem = False

    def _update_duration(self) -> None:
        rate = self.app.config.triggerbox.rate_hz
        try:
            n = parse_frames(self.query_one("#frames", Input).value, rate)
            text = f"{n} frames = {n / rate:.2f} s at {rate:g} Hz"
        except ConfigError:
            text = "frames: a count (1000) or seconds (4s)"
        self.query_one("#duration", Static).update(text)

    # ---- start / stop ------------------------------------------------------------
    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "start":
            self.action_start()
        elif event.button.id == "stop":
            self.action_stop()

    def read_form(self) -> tuple[TrialMeta, int]:
        """The trial meta and frame count from the fields; ConfigError naming the bad field."""
        cfg = self.app.config
        vals = {k: self.query_one(f"#{k}", Input).value.strip() for k in ("subject", "session", "trial", "note")}
        for what in ("subject", "session", "trial"):
            try:
                safe_name(vals[what], what)
            except ConfigError as exc:
                raise ConfigError(f"{exc} (the {what} field)") from None
        n = parse_frames(self.query_one("#frames", Input).value, cfg.triggerbox.rate_hz)
        meta = TrialMeta(subject=vals["subject"], session=vals["session"], trial=vals["trial"],
                         rig=cfg.rig_name, operator=cfg.operator, note=vals["note"])
        return meta, n

    def check_action(self, action: str, parameters) -> bool | None:
        running = getattr(self, "_cancel", None) is not None
        if action == "stop":
            return running              # ctrl+x shows only while a trial runs
        if action == "start":
            return not running
        return True

    def _lock_form(self, locked: bool) -> None:
        for key in self.FIELDS:
            self.query_one(f"#{key}", Input).disabled = locked
        self.query_one("#start", Button).disabled = locked
        self.query_one("#stop", Button).disabled = not locked
        self.refresh_bindings()

    def action_start(self) -> None:
        if self._cancel is not None:
            return
        problem = self.query_one("#problem", Static)
        try:
            meta, n = self.read_form()
            path = trial_path(self.app.data_dir, meta)
        except ConfigError as exc:
            problem.update(str(exc))
            self._form_problem = True
            return
        if self.app.rig is None or not self.app.rig.cameras:
            problem.update("the rig is not connected: press 1 for the Rig screen, then c to connect")
            return
        if path.exists():
            problem.update(f"{path.name} exists already: change the trial field")
            self._form_problem = True
            self.query_one("#trial", Input).focus()
            return
        problem.update("")
        self._form_problem = False
        self._cancel = threading.Event()
        self._stopping = False
        self._lock_form(True)
        self.query_one("#stop", Button).focus()
        self.query_one("#summary", Static).update(f"recording {meta.trial_id} -> {path}")
        self._wait = {"t0": time.monotonic(), "phase": "arming", "done": 0, "total": n, "since": 0.0, "at": 0,
                      "trial": meta.trial_id}
        self._tick()
        table = self.query_one("#percam", DataTable)
        for c in self.app.config.cameras:
            for col in ("expected", "received", "missing", "missing pulses"):
                table.update_cell(c.name, col, str(n) if col == "expected" else "", update_width=True)
        self.app.recording_what = f"{meta.trial_id}, starting"
        self.record_worker(meta, n, path, self._cancel)

    def on_unmount(self) -> None:
        self.app.finish_recording()

    def action_leave_field(self) -> None:
        """Escape: leave the field (so 1-5 switch screens again); never stops a recording."""
        if self._cancel is None:
            self.query_one("#start", Button).focus()
        else:
            self.query_one("#stop", Button).focus()
            self.notify("the recording goes on: ctrl+x stops it (and asks first)", timeout=4)

    def action_stop(self) -> None:
        """ctrl+x: ask, then stop the running trial (the frames so far are kept, marked incomplete)."""
        if self._cancel is None or self._stopping or isinstance(self.app.screen, ConfirmDialog):
            return
        cancel = self._cancel
        w = self._wait or {}

        def answered(yes: bool | None) -> None:
            if yes and cancel is self._cancel and not cancel.is_set():
                self._stopping = True
                cancel.set()
                self.query_one("#phase", Static).update("stopping: saving the frames captured so far ...")
        self.app.push_screen(ConfirmDialog(
            "Stop the recording?",
            f"{w.get('done', 0)} of {w.get('total', '?')} frames captured so far. Stopping saves them and marks "
            "the trial incomplete (cancelled by the user).", yes="Stop recording (y)",
            no="Keep recording (n / esc)"), answered)

    def _tick(self) -> None:
        """Every 0.25 s while a trial runs: the progress widgets, the phase line with elapsed and remaining time."""
        self._draw_progress()
        w = self._wait
        if w is None:
            return
        elapsed = time.monotonic() - w["t0"]
        if w["phase"] == "arming":
            text = f"arming the cameras, waiting for the first frames ... {eta_text(elapsed, 0, 0)}"
        else:
            verb = {"capture": "capturing", "save": "saving"}.get(w["phase"], w["phase"])
            text = (f"{verb}: {w['done']}/{w['total']} · " + eta_text(elapsed, w["done"], w["total"], w["since"],
                                                                        w["at"]))
        if self._stopping:
            text = "stopping: " + text
        self.query_one("#phase", Static).update(text)

    @work(thread=True, exclusive=True, group="record", exit_on_error=False)
    def record_worker(self, meta: TrialMeta, n: int, path, cancel: threading.Event) -> None:
        app = self.app
        report = None
        done = threading.Event()
        app.recording = (cancel, done)
        error = None
        earlier: list[str] = []
        try:
            # a trial left by a recorder that was killed (its frames, queued ones included) is finished first
            acquisition.finish_unfinished(
                app.data_dir, cancel=cancel, say=earlier.append,
                progress=lambda d, t: self.post_message(self.Progressed("finishing an unfinished trial", d, t, "")))
            report = acquisition.record(app.rig, meta, n, path, cancel=cancel, progress=self._progress)
        except Exception as exc:   # device errors or a bug: a dialog; the recorder has closed the trial file
            error = exc
        finally:
            app.recording = None
            done.set()             # before any call into the UI thread, which may be waiting for this
        if error is not None:
            self.fail(error, f"recording {meta.trial_id}")
        app.call_from_thread(self._finished, meta, report, path, earlier)

    def _progress(self, p) -> None:
        """Recorder progress callback (capture thread): forwarded as a message."""
        self.post_message(self.Progressed(p.phase, int(p.done), int(p.total), getattr(p, "message", ""),
                                          getattr(p, "received", ()), getattr(p, "missing", ())))

    def on_record_screen_progressed(self, msg: Progressed) -> None:
        """Keep the latest counts; the widgets are drawn from them by :meth:`_tick` (4 times a second).

        The recorder reports up to 20 times a second; redrawing the bar and the per-camera table
        for each report kept the event loop so busy that a key took 1-3 s to act during a trial."""
        w = self._wait
        if w is not None:
            elapsed = time.monotonic() - w["t0"]
            if w["phase"] != msg.phase:
                w.update(phase=msg.phase, since=elapsed, at=msg.done)
            w.update(done=msg.done, total=msg.total)
            verb = {"capture": "capturing", "save": "saving"}.get(msg.phase, msg.phase)
            self.app.recording_what = f"{w['trial']}: {verb}, {msg.done}/{msg.total} frames"
        self._latest = msg

    def _draw_progress(self) -> None:
        """The bar and the live per-camera counters (frames mapped to their pulses, pulses missed)."""
        msg, self._latest = self._latest, None
        if msg is None:
            return
        self.query_one("#capture", ProgressBar).update(total=max(msg.total, 1), progress=msg.done)
        rig = self.app.rig
        if msg.phase == "capture" and rig is not None and self._cancel is not None and msg.received:
            table = self.query_one("#percam", DataTable)
            for i, c in enumerate(rig.cameras):
                if i < len(msg.received):
                    table.update_cell(c.name, "received", str(msg.received[i]), update_width=True)
                    table.update_cell(c.name, "missing", str(msg.missing[i]), update_width=True)

    def _finished(self, meta: TrialMeta, report, path, earlier: list[str] | None = None) -> None:
        self._draw_progress()                        # the last counts, before the trial's state is cleared
        self._cancel = None
        self._wait = None
        self._stopping = False
        self.app.recording_what = ""
        if self.app.live_preview:
            self.app.toggle_live(True)
        self._lock_form(False)
        self.query_one("#start", Button).focus()     # next: ctrl+r again (trial number filled in) or 1-5
        if report is None:
            self.query_one("#phase", Static).update("recording failed (see the error); any frames saved are "
                                                    "in the trial file, marked incomplete")
            return
        self.query_one("#phase", Static).update("complete" if report.complete else f"INCOMPLETE: {report.reason}")
        table = self.query_one("#percam", DataTable)
        for cs in report.cameras:
            table.update_cell(cs.name, "expected", str(cs.expected), update_width=True)
            table.update_cell(cs.name, "received", str(cs.received), update_width=True)
            table.update_cell(cs.name, "missing", str(len(cs.missing_pulses)), update_width=True)
            table.update_cell(cs.name, "missing pulses", cs.missing_text[:40], update_width=True)
        self.query_one("#summary", Static).update(Text("\n".join([*(earlier or []), report.format()])))
        self.app.review_trial = report.path
        self.query_one("#trial", Input).value = next_trial(meta.trial)
