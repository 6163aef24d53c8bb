"""Record screen: trial fields (validated), frames or duration, start/stop, live progress, the summary.

The recording itself is labrig.acquire's Recorder, run in a thread worker
with a cancel Event; its progress callback (capture, then save) becomes
messages that move the bars. The trial file is the recorder's: whatever
happens in the UI, the recorder closes it (complete or incomplete with
the reason). After a trial the next trial number is filled in.
"""
from __future__ import annotations

import re
import threading

from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.message import Message
from textual.validation import ValidationResult, Validator
from textual.widgets import Button, DataTable, Input, Label, ProgressBar, Static

from labrig.errors import ConfigError
from labrig.store.trial import TrialMeta, safe_name, trial_path
from labrig.tui.core import core
from labrig.tui.screens.base import AreaScreen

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
    AUTO_FOCUS = "#start"
    BINDINGS = [Binding("ctrl+r", "start", "Start", priority=True),
                Binding("escape", "stop", "Stop")]
    DEFAULT_CSS = """
    RecordScreen .row { height: 1; margin: 0 1 0 0; }
    RecordScreen .row Label { width: 9; padding: 0 1; }
    RecordScreen .row Input { width: 1fr; height: 1; border: none; padding: 0 1; }
    RecordScreen .row Input:focus { border: none; background: $boost; }
    RecordScreen .row Input.-invalid { background: $error 30%; }
    RecordScreen #fields { height: auto; }
    RecordScreen #buttons { height: 1; }
    RecordScreen #buttons Button { height: 1; border: none; min-width: 10; margin: 0 1; }
    RecordScreen #problem { height: auto; color: $error; padding: 0 1; }
    RecordScreen ProgressBar { padding: 0 1; }
    RecordScreen #phase { height: 1; padding: 0 1; }
    RecordScreen #percam { height: 6; }
    RecordScreen #summary { height: 1fr; padding: 0 1; }
    """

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
                                placeholder="e.g. 1000 or 4s" if key == "frames" else "")
        with Horizontal(id="buttons"):
            yield Button("Start ^r", id="start", variant="success")
            yield Button("Stop esc", id="stop", variant="error", disabled=True)
            yield Static("", id="duration")
        yield Static("", id="problem")
        yield Static("idle", id="phase")
        yield ProgressBar(id="capture", total=100, show_eta=False)
        yield DataTable(id="percam", cursor_type="none")
        yield Static("", id="summary")

    def on_mount(self) -> None:
        self._cancel: threading.Event | None = None
        table = self.query_one("#percam", DataTable)
        for col in ("camera", "expected", "received", "missing", "missing pulses",):
            table.add_column(col, key=col)
        for c in self.app.config.cameras:
            table.add_row(c.name, "", "", "", "", key=c.name)
        self._update_duration()

    def on_input_changed(self, event: Input.Changed) -> None:
        if event.input.id == "frames":
            self._update_duration()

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
            safe_name(vals[what], what)
        n = parse_frames(self.query_one("#frames", Input).value, cfg.triggerbox.rate_hz)
        meta = TrialMeta(subject=vals["subject"], session=vals["session"], trial=vals["trial"],
                         rig=cfg.rig_name, operator=cfg.operator, note=vals["note"])
        return meta, n

    def action_start(self) -> None:
        if self._cancel is not None:
            return
        problem = self.query_one("#problem", Static)
        try:
            meta, n = self.read_form()
            path = trial_path(self.app.data_dir, meta)
        except ConfigError as exc:
            problem.update(str(exc))
            return
        if self.app.rig is None or not self.app.rig.cameras:
            problem.update("the rig is not connected (cameras and triggerbox): connect on the Rig screen (1, c)")
            return
        if path.exists():
            problem.update(f"{path} exists already: choose another trial name")
            return
        problem.update("")
        self._cancel = threading.Event()
        self.query_one("#start", Button).disabled = True
        self.query_one("#stop", Button).disabled = False
        self.query_one("#summary", Static).update(f"recording {meta.trial_id} -> {path}")
        table = self.query_one("#percam", DataTable)
        for c in self.app.config.cameras:
            for col in ("expected", "received", "missing", "missing pulses"):
                table.update_cell(c.name, col, str(n) if col == "expected" else "", update_width=True)
        self.record_worker(meta, n, path, self._cancel)

    def on_unmount(self) -> None:
        self.app.finish_recording()

    def action_stop(self) -> None:
        if self._cancel is None:
            self.query_one("#start", Button).focus()   # leave the field, so 1-5 switch screens again
            return
        if self._cancel is not None:
            self._cancel.set()
            self.query_one("#phase", Static).update("stopping ...")

    @work(thread=True, exclusive=True, group="record", exit_on_error=False)
    def record_worker(self, meta: TrialMeta, n: int, path, cancel: threading.Event) -> None:
        app = self.app
        summary = None
        rig = app.rig
        done = threading.Event()
        app.recording = (cancel, done)
        error = None
        try:
            rig.pause_live()
            rec = rig.rig.recorder(preview=rig.preview)
            summary = rec.record(meta, n, path=path, cancel=cancel, progress=self._progress)
        except Exception as exc:   # device errors or a bug: a dialog; the recorder has closed the trial file
            error = exc
        finally:
            app.recording = None
            done.set()             # before any call into the UI thread, which may be waiting for this
        if error is not None:
            self.fail(error, f"recording {meta.trial_id}")
        app.call_from_thread(self._finished, meta, summary, path)

    def _progress(self, p) -> None:
        """Recorder progress callback (capture thread): forwarded as a message."""
        self.post_message(self.Progressed(p.phase, int(p.done), int(p.total), getattr(p, "message", ""),
                                          getattr(p, "received", ()), getattr(p, "missing", ())))

    def on_record_screen_progressed(self, msg: Progressed) -> None:
        bar = self.query_one("#capture", ProgressBar)
        bar.update(total=max(msg.total, 1), progress=msg.done)
        verb = {"capture": "capturing", "save": "saving"}.get(msg.phase, msg.phase)
        rig = self.app.rig
        if msg.phase == "capture" and rig is not None and self._cancel is not None and msg.received:
            # live per-camera counters from the recorder (frames mapped to their pulses, pulses missed)
            table = self.query_one("#percam", DataTable)
            for i, c in enumerate(rig.cameras):
                if i < len(msg.received):
                    table.update_cell(c.name, "received", str(msg.received[i]), update_width=True)
                    table.update_cell(c.name, "missing", str(msg.missing[i]), update_width=True)
        self.query_one("#phase", Static).update(f"{verb}: {msg.done}/{msg.total} {msg.text}")

    def _finished(self, meta: TrialMeta, summary, path) -> None:
        self._cancel = None
        if self.app.live_preview:
            self.app.toggle_live(True)
        self.query_one("#start", Button).disabled = False
        self.query_one("#stop", Button).disabled = True
        if summary is None:
            self.query_one("#phase", Static).update("recording failed (see the error); any frames saved are "
                                                    "in the trial file, marked incomplete")
            return
        self.query_one("#phase", Static).update("complete" if summary.complete else f"INCOMPLETE: {summary.reason}")
        table = self.query_one("#percam", DataTable)
        ranges = core("labrig.acquire.summary", "ranges", "the trial summary")
        for cs in summary.cameras:
            table.update_cell(cs.name, "expected", str(cs.expected), update_width=True)
            table.update_cell(cs.name, "received", str(cs.received), update_width=True)
            table.update_cell(cs.name, "missing", str(len(cs.missing_pulses)), update_width=True)
            table.update_cell(cs.name, "missing pulses", (ranges(cs.missing_pulses) or "-")[:40], update_width=True)
        self.query_one("#summary", Static).update(summary.format())
        self.app.review_trial = summary.path or path
        self.query_one("#trial", Input).value = next_trial(meta.trial)
