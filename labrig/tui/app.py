"""LabrigApp: the terminal UI shell - one screen per area, keys 1-5, command palette, help, errors.

The app holds only what the screens share: the rig config, the data
directory, the trial currently selected for review, and the open rig
handle that labrig.acquire gives back (the TUI never opens a device itself).
Blocking core calls run in thread workers on the screens; errors reach
:meth:`LabrigApp.show_error`, which shows them in a dialog, never as a
traceback.
"""
from __future__ import annotations

import datetime as _dt
import sys
from pathlib import Path
from typing import Iterable

from textual.app import App, SystemCommand
from textual.binding import Binding
from textual.screen import Screen

from labrig.config import RigConfig, default_config
from labrig.tui.screens.calibrate import CalibrateScreen
from labrig.tui.screens.help import HelpScreen
from labrig.tui.screens.record import RecordScreen
from labrig.tui.screens.review import ReviewScreen
from labrig.tui.screens.rig import RigScreen
from labrig.tui.screens.track import TrackScreen
from labrig.tui.widgets.errors import ErrorDialog, cause_chain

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
                 rig_factory=None, today=None, graphics=None) -> None:
        super().__init__()
        self.config = config or default_config()
        self.config_path = None if config_path is None else Path(config_path)
        self.data_dir = Path(data_dir) if data_dir is not None else Path(self.config.data_dir)
        self.autoconnect = autoconnect
        self.live_preview = live_preview
        self.rig_factory = rig_factory      # config -> labrig.acquire.rig.Rig; None = open_rig
        self.today = today or _dt.date.today  # injectable clock for the default session name
        self.graphics = graphics            # (textual-image widget class, cell px) or None = half blocks
        self.review_trial: Path | None = None
        self.rig = None                     # labrig.tui.rigstate.RigHandle, None when closed
        self.recording: tuple | None = None  # (cancel Event, done Event) of the trial being recorded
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

    # ---- errors ----------------------------------------------------------------
    def show_error(self, exc: BaseException, doing: str = "") -> None:
        """Show ``exc`` with its causes in a dialog (call from the UI thread)."""
        self.push_screen(ErrorDialog(exc, doing))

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
