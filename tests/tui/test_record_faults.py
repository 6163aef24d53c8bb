"""Recording when things go wrong: a camera unplugged mid-trial, a bug in the UI during a trial."""
from __future__ import annotations

import asyncio

import pytest

from labrig.acquire.backends.sim import SimFaults
from labrig.store.trial import open_trial
from labrig.tui.app import LabrigApp
from labrig.tui.screens.record import RecordScreen
from labrig.tui.widgets.errors import ErrorDialog

from .conftest import H, W, wait_for

N = 20


def faulty_factory(faults):
    from labrig.acquire.rig import open_rig
    from labrig.sim.rig import SimRig

    def factory(config):
        return open_rig(config, sim_source=SimRig(seed=0, n_frames=40, width=W, height=H), faults=faults)
    return factory


async def start_trial(pilot, app, n=N):
    await wait_for(pilot, lambda: app.rig is not None, 30, "the rig to open")
    await pilot.press("2")
    scr = app.screen
    assert isinstance(scr, RecordScreen)
    scr.query_one("#subject").value = "m2"
    scr.query_one("#frames").value = str(n)
    await pilot.press("ctrl+r")
    return scr


def test_camera_unplugged_mid_trial_keeps_the_frames(cfg):
    async def run():
        app = LabrigApp(cfg, rig_factory=faulty_factory({"cam2": SimFaults(disconnect_at=8)}), live_preview=False)
        async with app.run_test(size=(80, 24)) as pilot:
            scr = await start_trial(pilot, app)
            await wait_for(pilot, lambda: "INCOMPLETE" in str(scr.query_one("#phase").render())
                           or any(isinstance(s, ErrorDialog) for s in app.screen_stack), 60, "the trial to end")
            return app.review_trial
    path = asyncio.run(run())
    assert path is not None
    with open_trial(path) as r:
        assert not r.complete and "cam2" in r.reason
        assert int((~r.missing("cam1")).sum()) > 0          # what was recorded is in the file


def test_a_ui_error_during_a_trial_does_not_lose_it(cfg, monkeypatch, busy_process_pilot):
    """A bug in a UI handler ends the app; the trial is still stopped cleanly and its file closed."""
    def broken(self, msg):
        raise ZeroDivisionError("a bug in the progress display")
    monkeypatch.setattr(RecordScreen, "on_record_screen_progressed", broken)

    async def run():
        app = LabrigApp(cfg, rig_factory=faulty_factory({}), live_preview=False)
        with pytest.raises(ZeroDivisionError):
            async with app.run_test(size=(80, 24)) as pilot:
                await start_trial(pilot, app, n=2000)
                await pilot.pause(10)
    asyncio.run(run())
    files = list(cfg.data_dir.rglob("*.h5"))
    assert len(files) == 1, list(cfg.data_dir.rglob("*"))
    with open_trial(files[0]) as r:
        assert not r.complete and "cancel" in r.reason
        assert int((~r.missing(0)).sum()) > 0


def test_a_trial_left_by_a_killed_recorder_is_finished_before_the_next(cfg, tmp_path, busy_process_pilot):
    """The TUI, like `labrig record`, finishes a trial whose recorder was killed (SIGKILL, here with its disk
    stuck): the frames still queued in its shared-memory ring are written, and the Record screen says so."""
    import os
    import subprocess
    import sys

    from tests.acquire.test_nothing_lost import ROOT, STUCK_DISK, _config, _wait_for
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-c", STUCK_DISK, "record", "-c", str(_config(tmp_path)), "-s", "m",
                             "-t", "t1", "--session", "s", "--prerender", "8", "-n", "600", "--save-mode", "after"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path)
    seen = _wait_for(proc, "capture", 60)
    proc.kill()
    proc.wait(10)
    partial = cfg.data_dir / "m" / "s" / "r-t1.h5.partial"
    assert partial.exists()

    async def run():
        app = LabrigApp(cfg, rig_factory=faulty_factory({}), live_preview=False)
        async with app.run_test(size=(100, 40)) as pilot:
            scr = await start_trial(pilot, app)
            await wait_for(pilot, lambda: "complete" in str(scr.query_one("#phase").render()).lower()
                           and scr._cancel is None, 90, "the trial to end")
            return str(scr.query_one("#summary").render())
    summary = asyncio.run(run())
    assert "finishing the unfinished trial" in summary and "recovered from the shared-memory frame ring" in summary
    assert not partial.exists()
    with open_trial(partial.with_name("r-t1.h5")) as r:
        assert not r.complete and "killed" in r.reason
        assert all(int((~r.missing(c)).sum()) >= seen for c in range(2))
