"""Point 4 of issue 15: the guided Calibrate screen (pilot tests of the real app on the simulated rig)."""
import asyncio
import json

import numpy as np

from labrig.tui.app import LabrigApp
from labrig.tui.screens.calibrate import CalibrateScreen
from labrig.tui.screens.track import TrackScreen
from labrig.tui.widgets.image import ImageView
from tests.tui.conftest import cfg, sim_factory, wait_for  # noqa: F401  (cfg is a fixture)
from tests.tui.test_end_to_end import click_image, no_error

CHOSEN = [0, 4, 8, 12, 16, 20]


async def _name(pilot, scr, view, c, m, xy):
    scr.marker = m
    view.zoom_to(8.0, *xy)
    await pilot.pause()
    await click_image(pilot, view, *xy)


def _map_styles(scr):
    text = scr.query_one("#calmap").content            # the rich Text the screen put there
    return {str(text)[sp.start:sp.end]: str(sp.style) for sp in text.spans}


def test_guidance_map_predictions_one_id_per_ball_unname_under_cursor(cfg):  # noqa: F811
    async def run():
        app = LabrigApp(cfg, rig_factory=sim_factory())
        async with app.run_test(size=(110, 36)) as pilot:
            await wait_for(pilot, lambda: app.rig is not None, 120, "the rig")
            await pilot.press("3")
            scr = app.screen
            assert isinstance(scr, CalibrateScreen)
            assert "no calibration" in str(scr.query_one("#calstatus").render())
            await pilot.press("o")
            await wait_for(pilot, lambda: scr.images, 180, "calibration images")
            sim, view = app.rig.sim, scr.query_one("#calimg", ImageView)
            assert "reverse" in _map_styles(scr).get("1", "")            # the map highlights id 1
            for m in CHOSEN[:5]:
                await _name(pilot, scr, view, 0, m, sim.marker_uv[0, m])
            assert "cam1" not in scr.predicted                            # 5 named: nothing predicted yet
            await _name(pilot, scr, view, 0, CHOSEN[5], sim.marker_uv[0, CHOSEN[5]])
            assert scr.named(0) == 6 and "cam1" in scr.predicted          # 6 named: every marker predicted
            err = np.linalg.norm(scr.predicted["cam1"] - sim.marker_uv[0], axis=1)
            assert np.median(err) < 3.0
            assert _map_styles(scr).get("1") == "green"                   # named ids green on the map
            # one id per ball: naming id 2 on the ball of id 1 moves the ball to id 2
            await _name(pilot, scr, view, 0, 1, sim.marker_uv[0, 0])
            assert np.isnan(scr.seeds[0, 0, 0]) and np.isfinite(scr.seeds[0, 1, 0])
            # the unname key works on the ball under the cursor, whatever the current id
            scr.marker = 20
            view.zoom_to(8.0, *sim.marker_uv[0, 8])
            await pilot.pause()
            await click_image(pilot, view, *sim.marker_uv[0, 8])          # names 21 there ...
            assert np.isnan(scr.seeds[0, 8, 0]) and np.isfinite(scr.seeds[0, 20, 0])
            scr.marker = 3
            await pilot.press("delete")                                    # ... and unnames the ball under the cursor
            assert np.isnan(scr.seeds[0, 20, 0]) and scr.marker == 20
            no_error(app)
    asyncio.run(run())


def test_gates_before_accepting_override_stored_and_rig_toml(cfg, tmp_path, monkeypatch):  # noqa: F811
    import functools

    from labrig.calibrate import service, shading_bias
    from labrig.calibrate.shading import ShadedFit
    from labrig.sim.lego import BALL_RADIUS
    # the screen's gates, not the lens model, the ball-size estimate or the shading correction:
    # the plain DLT, the object's ball diameter and no shading offset (those took 15 of this
    # test's 17 s; their own tests are in test_distortion.py and test_finding.py)
    monkeypatch.setattr(service, "calibrate_images", functools.partial(
        service.calibrate_images, distortion=False, ball_diameter=2 * BALL_RADIUS))
    monkeypatch.setattr(shading_bias, "shading_offset", lambda img, c, r: ShadedFit(
        np.zeros(2), r, 0.0, np.array([0.0, 0.0, -1.0]), 0.0, False))
    toml = tmp_path / "rig.toml"
    toml.write_text('data_dir = "%s"\n' % cfg.data_dir)

    async def run():
        app = LabrigApp(cfg, rig_factory=sim_factory(), config_path=toml)
        async with app.run_test(size=(110, 36)) as pilot:
            await wait_for(pilot, lambda: app.rig is not None, 120, "the rig")
            await pilot.press("4")
            assert isinstance(app.screen, TrackScreen)
            assert "no calibration" in str(app.screen.query_one("#trackphase").render())
            await pilot.press("3")
            scr = app.screen
            await pilot.press("o")
            await wait_for(pilot, lambda: scr.images, 180, "calibration images")
            sim = app.rig.sim
            for c in range(4):
                scr.seeds[c, CHOSEN] = sim.marker_uv[c, CHOSEN]
            scr.seeds[0, [0, 4]] = scr.seeds[0, [4, 0]]                   # two labels swapped in cam1
            shown = []                                     # what the status line says from the first moment
            busy = scr.busy
            scr.busy = lambda label: (busy(label), shown.append(str(scr.query_one("#calstatus").render())))
            await pilot.press("f")                         # (a fast fit may be done before the key returns)
            assert any("fitting the calibration ... " in t for t in shown), shown   # a wait shown
            await wait_for(pilot, lambda: scr.result is not None, 600, "the fit")
            no_error(app)
            table = scr.query_one("#residuals")
            assert "ok" != str(table.get_cell("cam1", "gate")) and str(table.get_cell("cam2", "gate")) == "ok"
            assert "FAIL" in str(scr.query_one("#calstatus").render())
            await pilot.press("a")                                         # refused: a gate fails
            await pilot.pause(0.5)
            assert getattr(app, "saved_calibration", None) is None
            assert "not saved" in str(scr.query_one("#calstatus").render())
            await pilot.press("A")                                         # explicit override
            await wait_for(pilot, lambda: getattr(app, "saved_calibration", None), 180, "saving")
            saved = json.loads((app.saved_calibration / "calibration.json").read_text())
            assert saved["override"].startswith("accepted in labrig tui despite: cam1")
            assert f'calibration = "{app.saved_calibration}"' in toml.read_text()
            status = scr.query_one("#calstatus")
            assert app.saved_calibration.name in str(status.render()) and "stored in" in str(status.render())
            # the message is longer than the screen is wide: it wraps onto more lines, none of it cut
            assert len(str(status.render())) > status.region.width and status.region.height >= 2
            no_error(app)
    asyncio.run(run())
