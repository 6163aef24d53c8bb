"""Track and Review: every action reachable (palette, keys), export writes the files, n visits every frame
needing a look, summaries agree, 80x24 shows an incomplete trial's problem, errors say which key fixes them."""
from __future__ import annotations

import asyncio
import threading

from labrig.store.tracks import STATUS
from labrig.track.service import init_path
from labrig.tui.app import LabrigApp
from labrig.tui.screens.review import ReviewScreen
from labrig.tui.screens.track import TrackScreen
from labrig.tui.widgets.confirm import ConfirmDialog
from labrig.tui.widgets.errors import ErrorDialog
from labrig.tui.widgets.export import ExportDialog

from .conftest import make_trial, small_config, wait_for


def _app(data, **kw):
    return LabrigApp(small_config(data), autoconnect=False, live_preview=False, log_path=data / "tui.log", **kw)


def _text(widget) -> str:
    return str(widget.render())


def _remapped(run):
    run.status[3, 0, 0] = STATUS["remapped"]
    run.status[5, 0, 1] = STATUS["predicted"]


async def _track_screen(pilot, app, n):
    await pilot.press("4")
    await wait_for(pilot, lambda: isinstance(app.screen, TrackScreen) and len(app.screen.paths) == n,
                   what=f"{n} trial(s) listed")
    return app.screen


def test_palette_offers_every_action_of_track_and_review(tmp_path):
    data = tmp_path / "data"
    make_trial(data, run=_remapped)

    async def run():
        app = _app(data)
        async with app.run_test(size=(80, 24)) as pilot:
            scr = await _track_screen(pilot, app, 1)
            titles = [c.title for c in app.get_system_commands(scr)]
            for word in ("Track (t)", "Cancel (c)", "Export (e)", "Attach cal (k)", "Method (m)", "Review (v)"):
                assert any(word in t for t in titles), (word, titles)
            await pilot.press("v")
            await wait_for(pilot, lambda: isinstance(app.screen, ReviewScreen) and app.screen.run is not None,
                           what="review")
            titles = [c.title for c in app.get_system_commands(app.screen)]
            for word in ("Save (w)", "Re-track (r)", "Cancel (c)", "Next look (n)", "Go to frame (g)"):
                assert any(word in t for t in titles), (word, titles)
    asyncio.run(run())


def test_export_from_the_tui_writes_the_files(tmp_path):
    data = tmp_path / "data"
    path = make_trial(data, run=_remapped)

    async def run():
        app = _app(data)
        async with app.run_test(size=(80, 24)) as pilot:
            await _track_screen(pilot, app, 1)
            await pilot.press("e")
            await pilot.pause()
            dlg = app.screen
            assert isinstance(dlg, ExportDialog)
            from labrig.export.service import formats
            assert [str(o.prompt) for o in dlg.query_one("#formats")._options] == list(formats())
            await pilot.press("ctrl+e")
            await wait_for(pilot, lambda: dlg.written, 60, "the export")
            assert "wrote" in _text(dlg.query_one("#exportstatus"))
            return dlg.written
    written = asyncio.run(run())
    out = path.parent / f"{path.stem}_export"
    assert set(written) == {"tidy"}
    assert written["tidy"] and all(p.exists() and p.parent == out for p in written["tidy"])
    assert (out / "tracks2d.csv").read_text().count("\n") > 8


def test_n_steps_through_every_frame_needing_a_look_and_track_shows_the_count(tmp_path):
    data = tmp_path / "data"
    make_trial(data, n=12, run=_remapped)

    async def run():
        app = _app(data)
        async with app.run_test(size=(100, 30)) as pilot:
            scr = await _track_screen(pilot, app, 1)
            summary = scr.query_one("#tracksummary")
            await wait_for(pilot, lambda: "to look at" in _text(summary), what="the run summary")
            assert "2 to look at" in _text(summary)
            await pilot.press("v")
            await wait_for(pilot, lambda: isinstance(app.screen, ReviewScreen) and app.screen.run is not None,
                           what="review")
            rev = app.screen
            rev.cam = 0
            seen = []
            for _ in range(3):
                await pilot.press("n")
                seen.append(rev.frame)
            assert seen == [3, 5, 5]
            assert "no frame to look at after 5" in _text(rev.query_one("#reviewstatus"))
    asyncio.run(run())


def test_80x24_shows_an_incomplete_trials_problem_and_the_rig(tmp_path):
    data = tmp_path / "data"
    make_trial(data, "001", n=6, got=2, reason="cancelled by the user", rig="rig1")
    make_trial(data, "001", n=6, rig="simrig", subject="m2")

    async def run():
        app = _app(data)
        async with app.run_test(size=(80, 24)) as pilot:
            scr = await _track_screen(pilot, app, 2)
            await pilot.pause()
            table = scr.query_one("#trials")
            cols = [str(c.label) for c in table.columns.values()]
            assert cols[:3] == ["trial", "status / problems", "tracking"]
            rows = {str(table.get_row_at(i)[0]): str(table.get_row_at(i)[1]) for i in range(table.row_count)}
            assert set(rows) == {"rig1-001", "simrig-001"}             # two rigs never read the same
            assert rows["rig1-001"].startswith("incomplete") and rows["simrig-001"] == "ok"
            assert sum(c.width + 2 for c in table.columns.values()) <= 80
    asyncio.run(run())


async def _review_with_a_correction(pilot, app):
    """From the Track screen to Review of the first trial's run, with one correction made there."""
    await _track_screen(pilot, app, 1)
    await pilot.press("v")
    await wait_for(pilot, lambda: isinstance(app.screen, ReviewScreen) and app.screen.run is not None,
                   what="review")
    rev = app.screen
    rev.corrections[(2, 0, 0)] = (120.0, 60.0)
    return rev


def test_quit_asks_when_review_work_is_unsaved(tmp_path):
    data = tmp_path / "data"
    make_trial(data, run=_remapped)

    async def run():
        app = _app(data)
        async with app.run_test(size=(80, 24)) as pilot:
            rev = await _review_with_a_correction(pilot, app)
            await pilot.press("ctrl+q")
            await pilot.pause()
            assert isinstance(app.screen, ConfirmDialog) and "correction" in app.screen.consequence
            await pilot.press("n")
            await pilot.pause()
            rev.unsaved = True
            await pilot.press("ctrl+q")
            await pilot.pause()
            assert "re-tracked run" in app.screen.consequence and "discards" in app.screen.consequence
            await pilot.press("y")
            await pilot.pause()
            return app.is_running
    assert asyncio.run(run()) is False


def test_a_retrack_can_be_cancelled_with_c(tmp_path, monkeypatch):
    data = tmp_path / "data"
    make_trial(data, run=_remapped)
    started = threading.Event()

    def slow_retrack(path, run, corrections, *, parent="", progress=None, cancel=None):
        started.set()
        for i in range(600):                       # up to a minute, unless cancelled
            if cancel():
                run.note = "cancelled at frame 3"
                return run
            progress(i % 8, 8)
            threading.Event().wait(0.1)
        raise AssertionError("never cancelled")
    monkeypatch.setattr("labrig.track.service.retrack", slow_retrack)

    async def run():
        app = _app(data)
        async with app.run_test(size=(80, 24)) as pilot:
            rev = await _review_with_a_correction(pilot, app)
            await pilot.press("r")
            await wait_for(pilot, lambda: started.is_set(), what="the re-track to start")
            await pilot.pause(0.5)
            assert "elapsed" in _text(rev.query_one("#reviewstatus"))
            await pilot.press("c")
            await wait_for(pilot, lambda: rev._cancel is None, 30, "the cancel")
            assert rev.unsaved and "cancelled" in _text(rev.query_one("#reviewstatus"))
            assert "unsaved" in _text(rev.query_one("#runsummary"))     # the summary stays
            await pilot.press("full_stop")
            assert "unsaved" in _text(rev.query_one("#runsummary"))
    asyncio.run(run())


def test_user_errors_name_the_key_and_bugs_show_the_log(tmp_path):
    data = tmp_path / "data"
    path = make_trial(data)
    init_path(path).write_text("camera,paw,frame,x,y\n")

    async def run():
        app = _app(data)
        async with app.run_test(size=(80, 24)) as pilot:
            scr = await _track_screen(pilot, app, 1)
            while scr.method != "slic3d":
                await pilot.press("m")
            await pilot.press("t")                      # no calibration: the key that attaches one
            await pilot.pause()
            assert "press k" in _text(scr.query_one("#trackphase"))
            await pilot.press("k")                      # nothing accepted, none configured: says where
            await wait_for(pilot, lambda: isinstance(app.screen, ErrorDialog), what="the error")
            dlg = app.screen
            assert dlg.title_text.startswith("Error") and "Calibrate screen (3, then a)" in dlg.lines[0]
            assert not dlg.query("#logpath")
            await pilot.press("enter")
            app.call_later(app.show_error, ZeroDivisionError("a bug"), "testing")
            await pilot.pause()
            dlg = app.screen
            assert dlg.title_text.startswith("Internal error")
            assert str(app.log_path) in _text(dlg.query_one("#logpath"))
            await pilot.press("enter")
    asyncio.run(run())
    assert "ZeroDivisionError" in (data / "tui.log").read_text()
