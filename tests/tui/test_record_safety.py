"""Recording safely: Esc never stops a trial, stopping asks, the form is locked, quitting asks; typing
goes into the subject; a fixed field clears its error; the wait is counted from the first moment."""
from __future__ import annotations

import asyncio

from labrig.store.trial import open_trial
from labrig.tui.app import LabrigApp
from labrig.tui.screens.record import RecordScreen
from labrig.tui.widgets.confirm import ConfirmDialog

from .conftest import sim_factory, wait_for


def _text(widget) -> str:
    return str(widget.render())


def test_esc_keeps_recording_stop_asks_and_quit_asks(cfg, busy_process_pilot):
    async def run():
        app = LabrigApp(cfg, rig_factory=sim_factory(prerender=20), live_preview=False, log_path=cfg.data_dir / "tui.log")
        async with app.run_test(size=(80, 24)) as pilot:
            await wait_for(pilot, lambda: app.rig is not None, 60, "the rig to open")
            await pilot.press("2")
            scr = app.screen
            assert isinstance(scr, RecordScreen)
            await pilot.press(*"m3")                        # focus starts in the subject field
            scr.query_one("#frames").value = "3000"
            await pilot.press("ctrl+r")
            assert scr._cancel is not None
            assert "elapsed" in _text(scr.query_one("#phase"))       # feedback from the first moment
            assert scr.query_one("#note").disabled and scr.query_one("#subject").disabled
            await pilot.press("escape")
            await pilot.press(*"xyz")                        # keys during a trial go nowhere
            await pilot.pause(0.5)
            assert not scr._cancel.is_set() and app.recording is not None
            assert scr.query_one("#note").value == "" and app.current_mode == "record"
            # ctrl+q asks and says what happens to the trial; n stays
            await pilot.press("ctrl+q")
            await pilot.pause()
            assert isinstance(app.screen, ConfirmDialog)
            assert "recording is running" in app.screen.consequence and "incomplete" in app.screen.consequence
            await pilot.press("n")
            await pilot.pause()
            assert app.is_running and not scr._cancel.is_set()
            # ctrl+x asks; escape keeps recording
            await pilot.press("ctrl+x")
            await pilot.pause()
            assert isinstance(app.screen, ConfirmDialog) and "Stop the recording" in app.screen.question
            await pilot.press("escape")
            await pilot.pause(0.3)
            assert not scr._cancel.is_set()
            # ctrl+x, y stops; the trial is kept, marked incomplete
            await pilot.press("ctrl+x")
            await pilot.pause()
            await pilot.press("y")
            await wait_for(pilot, lambda: scr._cancel is None, 120, "the trial to end")
            assert "INCOMPLETE" in _text(scr.query_one("#phase"))
            assert not scr.query_one("#subject").disabled
            return app.review_trial
    path = asyncio.run(run())
    with open_trial(path) as r:
        assert not r.complete and "cancel" in r.reason


def test_typing_fills_the_subject_and_a_fixed_field_clears_its_error(cfg):
    async def run():
        app = LabrigApp(cfg, autoconnect=False, live_preview=False)
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.press("2")
            scr = app.screen
            await pilot.press(*"m12")
            await pilot.pause()
            assert scr.query_one("#subject").value == "m12" and app.current_mode == "record"
            scr.query_one("#subject").value = ""
            await pilot.press("ctrl+r")
            await pilot.pause()
            problem = scr.query_one("#problem")
            assert "subject" in _text(problem)
            scr.query_one("#subject").focus()
            await pilot.press("a")
            await pilot.pause()
            assert _text(problem).strip() == ""                  # fixed: the error goes
            await pilot.press("ctrl+r")                          # now the rig is missing: says which key
            await pilot.pause()
            assert "press 1" in _text(problem) and "c to connect" in _text(problem)
    asyncio.run(run())
