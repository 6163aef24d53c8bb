"""Navigation: keys 1-5, the command palette, help; ``labrig tui`` argument handling."""
from __future__ import annotations

import asyncio

from labrig.cli import main
from labrig.tui.app import LabrigApp
from labrig.tui.screens.help import HelpScreen


def _run(app, steps):
    async def go():
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()
            return await steps(pilot)
    return asyncio.run(go())


def test_keys_switch_screens_and_back(cfg):
    async def steps(pilot):
        seen = []
        for key in "23451":
            await pilot.press(key)
            await pilot.pause()
            seen.append((pilot.app.current_mode, pilot.app.screen.AREA))
            if key == "2":                  # the Record screen opens typing into the subject: escape leaves it
                await pilot.press("escape")
        return seen
    seen = _run(LabrigApp(cfg, autoconnect=False), steps)
    assert seen == [("record", "Record"), ("calibrate", "Calibrate"), ("track", "Track"), ("review", "Review"),
                    ("rig", "Rig")]


def test_command_palette_goes_to_a_screen_and_help(cfg):
    async def steps(pilot):
        await pilot.press("ctrl+p")
        await pilot.pause()
        await pilot.press(*"Track screen")
        await pilot.pause(0.5)
        await pilot.press("enter")
        await pilot.pause(0.3)
        mode = pilot.app.current_mode
        await pilot.press("question_mark")
        await pilot.pause()
        helped = isinstance(pilot.app.screen, HelpScreen)
        await pilot.press("escape")
        await pilot.pause()
        return mode, helped, isinstance(pilot.app.screen, HelpScreen)
    assert _run(LabrigApp(cfg, autoconnect=False), steps) == ("track", True, False)


def test_typing_digits_in_a_field_does_not_switch_screens(cfg):
    async def steps(pilot):
        await pilot.press("2")
        await pilot.click("#trial")
        pilot.app.screen.query_one("#trial").value = ""
        await pilot.press(*"007")
        await pilot.pause()
        return pilot.app.current_mode, pilot.app.screen.query_one("#trial").value
    assert _run(LabrigApp(cfg, autoconnect=False), steps) == ("record", "007")


def test_labrig_tui_reports_a_bad_config_in_one_line(tmp_path, capsys):
    bad = tmp_path / "rig.toml"
    bad.write_text("rig_name = 'x'\nbogus = 1\n")
    assert main(["tui", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bogus" in err and "Traceback" not in err


def test_real_rig_config_is_not_called_simulated(cfg):
    cfg.triggerbox.port = "/dev/ttyACM0"
    app = LabrigApp(cfg, autoconnect=False)
    assert not app.simulated and "SIMULATED" not in app.sub_title
