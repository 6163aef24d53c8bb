"""The Track screen without an init file: `t` starts from the automatic start; when it is unsure of a paw it
says which, and the Review screen opens with the sure paws placed (issues 12 and 17)."""
from __future__ import annotations

import asyncio

from labrig.store.trial import TrialMeta, list_tracking_runs
from labrig.tui.app import LabrigApp
from labrig.tui.screens.review import ReviewScreen
from labrig.tui.screens.track import TrackScreen
from tests.service.sim_store import write_sim_trial

from .conftest import small_config, wait_for


def _sim_trial(data, seed: int, n: int = 3):
    """A full-frame calibrated trial of the simulated rig (the frames as recorded), no init file."""
    return write_sim_trial(data / "m1" / "s1" / "simrig-001.h5", seed=seed, frames=n, width=2048, height=700,
                           meta=TrialMeta("m1", "s1", "001", "simrig"), init=False, recorded=True)


def _phase(scr) -> str:
    return str(scr.query_one("#trackphase").render())


async def _track(app, pilot):
    await pilot.press("4")
    await wait_for(pilot, lambda: isinstance(app.screen, TrackScreen) and app.screen.paths, 30, "the trial list")
    scr = app.screen
    while scr.method != "slic3d":
        await pilot.press("m")
    await pilot.press("t")
    await wait_for(pilot, lambda: any(w in _phase(scr) for w in ("saved", "unsure", "failed")), 120, "tracking")
    return scr


def test_track_without_init_uses_the_automatic_start_and_names_the_unsure_paws(tmp_path, busy_process_pilot):
    sure, unsure = tmp_path / "a" / "data", tmp_path / "b" / "data"
    p_sure, p_unsure = _sim_trial(sure, seed=4), _sim_trial(unsure, seed=15)   # 15: front_left unsure

    async def run():
        app = LabrigApp(small_config(sure), autoconnect=False, live_preview=False)
        async with app.run_test(size=(100, 30)) as pilot:
            scr = await _track(app, pilot)
            assert "saved run_001" in _phase(scr), _phase(scr)
        assert list_tracking_runs(p_sure) == ["run_001"]

        app = LabrigApp(small_config(unsure), autoconnect=False, live_preview=False)
        async with app.run_test(size=(100, 30)) as pilot:
            scr = await _track(app, pilot)
            assert "the automatic start is unsure of front_left" in _phase(scr), _phase(scr)
            assert list_tracking_runs(p_unsure) == []
            await pilot.press("v")
            await wait_for(pilot, lambda: isinstance(app.screen, ReviewScreen) and app.screen.reader is not None,
                           30, "the Review screen")
            rev = app.screen
            placed = {(c, p) for (_, c, p) in rev.init}
            assert len(placed) == 6 and (2, 2) not in placed and (3, 2) not in placed   # front_left: cam3, cam4
    asyncio.run(run())
