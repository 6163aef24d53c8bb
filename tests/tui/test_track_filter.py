"""The Track screen's filter: only trials whose subject, session or name match every word are listed."""
from __future__ import annotations

import asyncio

import numpy as np

from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter
from labrig.tui.app import LabrigApp
from labrig.tui.screens.track import TrackScreen

from .conftest import H, W, small_config, wait_for

SIDES = ["right", "right", "left", "left"]


def _trial(data, subject, session, name):
    cams = [CameraSpec(f"cam{c + 1}", W, H, None, SIDES[c]) for c in range(4)]
    meta = TrialMeta(subject, session, name, "simrig", start_time="2026-01-02T10:00:00+00:00")
    w = TrialWriter.create(data / subject / session / f"simrig-{name}.h5", cameras=cams, n_frames=2,
                           rate_hz=250.0, meta=meta, check_disk=False)
    for f in range(2):
        for c in range(4):
            w.write_frame(c, f, rgb=np.zeros((H, W, 3), np.uint8), counter=f + 1, cam_timestamp=f / 250,
                          host_time=f / 250, pulse=f)
    return w.close()


def test_filter_narrows_the_trial_list_and_says_when_nothing_matches(tmp_path):
    data = tmp_path / "data"
    _trial(data, "m1", "2026-01-02", "001")
    _trial(data, "m2", "2026-01-02", "001")
    _trial(data, "m2", "2026-01-03", "002")
    asyncio.run(_steps(LabrigApp(small_config(data), autoconnect=False, live_preview=False)))


async def _steps(app):
    async with app.run_test(size=(100, 30)) as pilot:
        await pilot.press("4")
        await wait_for(pilot, lambda: isinstance(app.screen, TrackScreen) and len(app.screen.paths) == 3,
                       what="three trials listed")
        scr = app.screen
        await pilot.press("slash", "m", "2")
        await wait_for(pilot, lambda: len(scr.paths) == 2, what="filter m2")
        assert all("/m2/" in p for p in scr.paths)
        await pilot.press("space", "0", "3")                    # every word must match: m2 and ...03
        await wait_for(pilot, lambda: len(scr.paths) == 1, what="filter m2 03")
        assert scr.paths[0].endswith("simrig-002.h5")
        await pilot.press("x")
        await wait_for(pilot, lambda: not scr.paths, what="no match")
        assert "no trial matches" in str(scr.query_one("#trackphase").render())
        for _ in range(5):
            await pilot.press("backspace")
        await wait_for(pilot, lambda: len(scr.paths) == 3, what="filter cleared")
        await pilot.press("enter")                              # back to the table
        assert app.focused is scr.query_one("#trials")
