"""Rig screen: live status of the simulated rig, and a clear state when the triggerbox goes away."""
from __future__ import annotations

import asyncio

from labrig.tui.app import LabrigApp
from labrig.tui.widgets.image import ImageView

from .conftest import sim_factory, wait_for


def test_live_preview_then_unplugged_triggerbox(cfg):
    async def run():
        app = LabrigApp(cfg, rig_factory=sim_factory(), live_preview=True)
        async with app.run_test(size=(80, 24)) as pilot:
            await wait_for(pilot, lambda: app.rig is not None, 30, "the rig to open")
            box = app.screen.query_one("#box")
            await wait_for(pilot, lambda: "250.00 Hz" in str(box.render()), 10, "the rate")
            assert "firmware protocol 14" in str(box.render())
            # decimated previews arrive in every camera's view
            views = list(app.screen.query(ImageView))
            await wait_for(pilot, lambda: all(v.image is not None for v in views), 30, "previews")
            assert all(v.image.shape[1] <= 256 for v in views)           # decimated, not full frames
            await wait_for(pilot, lambda: "µs rms" in str(box.render()), 20, "a clock fit")
            table = app.screen.query_one("#cams")
            assert table.get_cell("cam1", "size") == "512x176"
            # one software-triggered frame per camera (the Calibrate screen's grab on a real rig)
            frames = await asyncio.to_thread(app.rig.grab)
            assert [f.shape for f in frames] == [(176, 512)] * 4
            assert not app.rig.live and all(c.state == "open" for c in app.rig.cameras)
            app.rig.box.port.unplug()                                    # pull the USB cable
            await wait_for(pilot, lambda: "DISCONNECTED" in str(box.render()), 20, "the disconnected state")
            await pilot.press("l")                                       # stop the live view
    asyncio.run(run())
