"""ExportDialog: export a trial's latest tracking run in the formats of ``labrig export``, with progress.

The formats are labrig.export.service.formats(), so a format added to
labrig.export appears here unchanged; the worker is one call to
labrig.export.service.export.
"""
from __future__ import annotations

import threading
import time
from pathlib import Path

from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Input, Label, ProgressBar, SelectionList, Static

from labrig.export import service as exporting
from labrig.tui.widgets.eta import eta_text

DEFAULT_FORMATS = ("tidy",)


class ExportDialog(ModalScreen[None]):
    """Space ticks formats, ctrl+e (or enter in the folder field) exports, escape closes (or stops)."""

    DEFAULT_CSS = """
    ExportDialog { align: center middle; }
    ExportDialog > Vertical { width: 76; max-width: 100%; height: auto; max-height: 100%;
                              border: thick $primary; background: $surface; padding: 0 1; }
    ExportDialog SelectionList { height: auto; max-height: 8; }
    ExportDialog #exportdir { height: 1; border: none; padding: 0 1; }
    ExportDialog #exportstatus { height: auto; }
    ExportDialog #exportfilesbox { height: auto; max-height: 6; }
    """
    BINDINGS = [Binding("ctrl+e", "export", "Export", priority=True), Binding("escape", "close", "Close")]

    def __init__(self, trial: str | Path) -> None:
        super().__init__()
        self.trial = Path(trial)
        self._cancel: threading.Event | None = None
        self.written: dict[str, list[Path]] = {}
        self._t0 = 0.0

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Label(f"Export {self.trial.name} (latest tracking run)", id="exporttitle")
            yield SelectionList[str](*[(f, f, f in DEFAULT_FORMATS) for f in exporting.formats()], id="formats")
            yield Label("folder (enter or ctrl+e exports; space ticks a format; esc closes):")
            yield Input(str(exporting.default_out_dir(self.trial)), id="exportdir")
            yield ProgressBar(id="exportbar", total=100, show_eta=False)
            yield Static("", id="exportstatus")
            with VerticalScroll(id="exportfilesbox"):
                yield Static("", id="exportfiles")

    def on_mount(self) -> None:
        self.query_one("#formats", SelectionList).focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self.action_export()

    def status(self, text: str) -> None:
        self.query_one("#exportstatus", Static).update(Text(text))

    def action_export(self) -> None:
        if self._cancel is not None:
            return
        names = list(self.query_one("#formats", SelectionList).selected)
        if not names:
            self.status("tick at least one format (space) first")
            return
        folder = self.query_one("#exportdir", Input).value.strip()
        if not folder:
            self.status("give an output folder (the folder field)")
            return
        self._cancel = threading.Event()
        self._t0 = time.monotonic()
        self.status(f"exporting {', '.join(names)} ...")
        self.export_worker(names, Path(folder), self._cancel)

    def action_close(self) -> None:
        if self._cancel is not None:
            self._cancel.set()
            self.status("stopping after the current format ...")
            return
        self.dismiss(None)

    @work(thread=True, exclusive=True, group="export", exit_on_error=False)
    def export_worker(self, names: list[str], out: Path, cancel: threading.Event) -> None:
        written = None
        try:
            written = exporting.export(self.trial, names, out, cancel=cancel.is_set,
                                       progress=lambda f, d, t: self.app.call_from_thread(self._progress, f, d, t,
                                                                                          names))
        except Exception as exc:
            self.app.error_from_thread(exc, f"exporting {self.trial.name}")
        self.app.call_from_thread(self._done, written, out)

    def _progress(self, fmt: str, done: int, total: int, names: list[str]) -> None:
        i = names.index(fmt) if fmt in names else 0
        whole = (i + (done / total if total else 0)) / len(names)
        self.query_one("#exportbar", ProgressBar).update(total=1000, progress=int(1000 * whole))
        elapsed = time.monotonic() - self._t0
        self.status(f"exporting {fmt} ({i + 1} of {len(names)}): {done}/{total} · "
                    f"{eta_text(elapsed, whole, 1.0)}")

    def _done(self, written, out: Path) -> None:
        stopped = self._cancel is not None and self._cancel.is_set()
        self._cancel = None
        if written is None:
            self.status("export failed (see the error)")
            return
        self.written = written
        files = [str(p) for paths in written.values() for p in paths]
        self.query_one("#exportbar", ProgressBar).update(total=1, progress=1)
        self.status(f"{'stopped: ' if stopped else ''}wrote {len(files)} file(s) to {out} "
                    f"in {time.monotonic() - self._t0:.1f} s · esc closes")
        self.query_one("#exportfiles", Static).update(Text("\n".join(files)))
