"""The doctor panel on the TUI's Rig screen (key d): the same checks as `labrig doctor`, with fixes."""
from __future__ import annotations

import asyncio

from labrig.tui.app import LabrigApp
from tests.tui.conftest import sim_factory, small_config, wait_for


def test_rig_screen_doctor_panel(tmp_path):
    cfg = small_config(tmp_path / "data")
    cfg.cameras[0].exposure_us = 3900.0                   # + readout of 176 lines > 4 ms at 250 Hz

    async def run():
        app = LabrigApp(cfg, rig_factory=sim_factory())
        async with app.run_test(size=(120, 40)) as pilot:
            await wait_for(pilot, lambda: app.rig is not None, 30, "the rig to open")
            table = app.screen.query_one("#doctor")
            assert not table.display
            await pilot.press("d")
            assert table.display and "disconnect the rig first" in str(table.get_row_at(0))
            await pilot.press("x")
            await pilot.press("d")
            await wait_for(pilot, lambda: table.row_count > 5, 60, "the doctor's checks")
            rows = [table.get_row_at(i) for i in range(table.row_count)]
            by = {str(r[0]): r for r in rows}
            assert "OK" in str(by["clock model"][1]) and "FAIL" in str(by["sensor timing cam1"][1])
            assert "fix: use an exposure below" in str(by["sensor timing cam1"][2])
    asyncio.run(run())
