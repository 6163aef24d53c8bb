"""LabrigApp: the terminal UI shell - one screen per area, keys 1-5, command palette, help, errors.

The app holds only what the screens share: the rig config, the data
directory, the trial currently selected for review, and the open rig
handle that labrig.acquire gives back (the TUI never opens a device itself).
Blocking use cases (labrig.acquire.service, labrig.track.service,
labrig.calibrate.service, labrig.export.service) run in thread workers on
the screens; errors reach
:meth:`LabrigApp.show_error`, which shows them in a dialog, never as a
traceback (a bug's traceback goes to the log file the dialog names).
Quitting asks first when a recording runs or a screen has unsaved work.
"""
from __future__ import annotations

import datetime as _dt
import logging
import os
import sys
from pathlib import Path
from typing import Callable, Iterable

from textual.app import App, SystemCommand
from textual.binding import Binding
from textual.screen import Screen

from labrig.config import RigConfig, default_config
from labrig.tui.commands import default_rig_factory
from labrig.tui.screens.calibrate import CalibrateScreen
from labrig.tui.screens.help import HelpScreen
from labrig.tui.screens.record import RecordScreen
from labrig.tui.screens.review import ReviewScreen
from labrig.tui.screens.rig import RigScreen
from labrig.tui.screens.track import TrackScreen
from labrig.tui.widgets.confirm import ConfirmDialog
from labrig.tui.widgets.errors import ErrorDialog, cause_chain, is_bug

logger = logging.getLogger(__name__)


def default_log_path() -> Path:
    """Where the UI logs (tracebacks of bugs included): $XDG_STATE_HOME/labrig/tui.log."""
    state = os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state"
    return Path(state) / "labrig" / "tui.log"

AREAS = [("rig", "Rig", "triggerbox and camera status, live preview"),
         ("record", "Record", "record a trial"),
         ("calibrate", "Calibrate", "calibrate the cameras from the Lego object"),
         ("track", "Track", "track the session's trials"),
         ("review", "Review", "review and correct tracked paws")]


class LabrigApp(App):
    """The labrig terminal UI. ``autoconnect=False`` leaves the devices closed until asked."""

    TITLE = "labrig"
    CSS = """
    Screen { layout: vertical; }
    .banner { height: 1; background: $warning 30%; color: $text; padding: 0 1; }
    .missing { color: $error; padding: 0 1; }
    .status { height: auto; padding: 0 1; }
    .box { border: round $primary 50%; height: auto; }
    """
    MODES = {"rig": RigScreen, "record": RecordScreen, "calibrate": CalibrateScreen,
             "track": TrackScreen, "review": ReviewScreen}
    DEFAULT_MODE = "rig"
    BINDINGS = [
        Binding("1", "area('rig')", "Screens", key_display="1-5"),
        Binding("2", "area('record')", "Record", show=False),
        Binding("3", "area('calibrate')", "Calibrate", show=False),
        Binding("4", "area('track')", "Track", show=False),
        Binding("5", "area('review')", "Review", show=False),
        Binding("question_mark,f1", "help", "Help", key_display="?"),
        Binding("ctrl+q", "quit", "Quit", priority=True, show=False),
    ]

    def __init__(self, config: RigConfig | None = None, *, config_path: str | Path | None = None,
                 data_dir: str | Path | None = None, autoconnect: bool = True, live_preview: bool = True,
                 rig_factory=None, today=None, graphics=None, log_path: str | Path | None = None) -> None:
        super().__init__()
        self.log_path = Path(log_path) if log_path is not None else default_log_path()
        self._log_handler: logging.Handler | None = None
        self.unsaved: dict[str, Callable[[], str]] = {}   # screen -> "what is unsaved" ('' = nothing)
        self.config = config or default_config()
        self.config_path = None if config_path is None else Path(config_path)
        self.data_dir = Path(data_dir) if data_dir is not None else Path(self.config.data_dir)
        self.autoconnect = autoconnect
        self.live_preview = live_preview
        # config -> labrig.acquire.rig.Rig; the default injects the simulated scene for sim cameras
        self.rig_factory = rig_factory or default_rig_factory
        self.today = today or _dt.date.today  # injectable clock for the default session name
        self.graphics = graphics            # (textual-image widget class, cell px) or None = half blocks
        self.review_trial: Path | None = None
        self.rig = None                     # labrig.acquire.live.LiveRig, None when closed
        self.recording: tuple | None = None  # (cancel Event, done Event) of the trial being recorded
        self.recording_what = ""            # e.g. "m1/2026-01-02/001, 120/500 frames" for the quit question
        self.simulated = self.config.is_simulated
        self.sub_title = ("SIMULATED RIG" if self.simulated else self.config.rig_name)

    # ---- navigation ------------------------------------------------------------
    def action_area(self, mode: str) -> None:
        if self.current_mode != mode:
            self.switch_mode(mode)

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())

    def get_system_commands(self, screen: Screen) -> Iterable[SystemCommand]:
        yield from super().get_system_commands(screen)
        for i, (mode, name, help_text) in enumerate(AREAS, 1):
            yield SystemCommand(f"{name} screen ({i})", help_text, lambda m=mode: self.action_area(m))
        yield SystemCommand("Help", "keys and screens of labrig", self.action_help)
        commands = getattr(screen, "palette_commands", None)
        if commands is not None:
            for title, help_text, callback in commands():
                yield SystemCommand(title, help_text, callback)

    # ---- quitting ------------------------------------------------------------------
    def quit_consequences(self) -> list[str]:
        """What quitting now would do to a running recording or unsaved work (empty: nothing)."""
        out = []
        if self.recording is not None:
            out.append(f"A recording is running ({self.recording_what}). Quitting stops it: the frames "
                       "captured so far are saved and the trial is marked incomplete.")
        for what in self.unsaved.values():
            text = what()
            if text:
                out.append(f"Unsaved: {text}. Quitting discards it.")
        return out

    async def action_quit(self) -> None:
        """ctrl+q: quit at once when nothing would be lost, else ask and say what happens."""
        consequences = self.quit_consequences()
        if not consequences:
            self.exit()
            return
        if isinstance(self.screen, ConfirmDialog):
            return

        def answered(yes: bool | None) -> None:
            if yes:
                self.exit()
        self.push_screen(ConfirmDialog("Quit labrig?", "\n".join(consequences), yes="Quit (y)",
                                       no="Stay (n / esc)"), answered)

    # ---- logging ---------------------------------------------------------------------
    def on_mount(self) -> None:
        try:
            self.log_path.parent.mkdir(parents=True, exist_ok=True)
            handler = logging.FileHandler(self.log_path)
        except OSError as exc:
            print(f"labrig tui: cannot log to {self.log_path}: {exc}", file=sys.stderr)
            return
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        root = logging.getLogger("labrig")
        root.addHandler(handler)
        if root.level == logging.NOTSET or root.level > logging.INFO:
            root.setLevel(logging.INFO)
        self._log_handler = handler

    # ---- errors ----------------------------------------------------------------
    def show_error(self, exc: BaseException, doing: str = "") -> None:
        """Show ``exc`` with its causes in a dialog (call from the UI thread); a bug's traceback goes to the log."""
        if is_bug(exc):
            logger.error("internal error while %s", doing or "working", exc_info=exc)
        else:
            logger.warning("error while %s: %s", doing or "working", exc)
        self.push_screen(ErrorDialog(exc, doing, log_path=self.log_path))

    def error_from_thread(self, exc: BaseException, doing: str = "") -> None:
        """Show ``exc`` from a worker thread (on stderr when the app has already gone)."""
        try:
            self.call_from_thread(self.show_error, exc, doing)
        except RuntimeError:
            print(f"labrig tui: error while {doing}: " + " <- ".join(cause_chain(exc)), file=sys.stderr)

    # ---- the rig -----------------------------------------------------------------
    def toggle_live(self, on: bool | None = None) -> None:
        """Start (or stop) the idle live preview of the open rig in a thread worker."""
        rig = self.rig
        if rig is None:
            return
        if on is None:
            on = not rig.live
        if not on:
            self.run_worker(rig.pause_live, thread=True, group="pause", exit_on_error=False)
        elif not rig.live:
            self.run_worker(lambda: self._live(rig), thread=True, group="live", exclusive=True,
                            exit_on_error=False)

    def _live(self, rig) -> None:
        try:
            rig.run_live()
        except Exception as exc:
            self.error_from_thread(exc, "showing the live preview")

    async def on_unmount(self) -> None:
        self.finish_recording()
        self.close_rig()
        handler, self._log_handler = self._log_handler, None
        if handler is not None:
            logging.getLogger("labrig").removeHandler(handler)
            handler.close()

    def finish_recording(self, timeout: float = 120.0) -> None:
        """On exit (even after a UI error): stop a running trial and let the recorder close its file."""
        if self.recording is not None:
            cancel, done = self.recording
            cancel.set()
            done.wait(timeout)

    def close_rig(self) -> None:
        rig, self.rig = self.rig, None
        if rig is not None and hasattr(rig, "close"):
            rig.close()
