"""Fixtures of the terminal-UI tests: a small simulated rig (512x176 frames) and a temporary data dir."""
from __future__ import annotations

import time

import pytest

from labrig.config import default_config

W, H = 512, 176


def small_config(data_dir):
    cfg = default_config()
    for c in cfg.cameras:
        c.roi.width, c.roi.height = W, H
    return cfg.model_copy(update={"data_dir": data_dir})


def sim_factory(n_frames: int = 40):
    """open_rig with a small SimRig (the config's ROI is the sim frame size)."""
    from labrig.acquire.rig import open_rig
    from labrig.sim.rig import SimRig

    def factory(config):
        return open_rig(config, sim_source=SimRig(seed=0, n_frames=n_frames, width=W, height=H))
    return factory


async def wait_for(pilot, cond, timeout: float = 60.0, what: str = "condition"):
    """Let the app run until ``cond()`` is true; fail the test after ``timeout`` seconds."""
    from labrig.tui.widgets.errors import ErrorDialog
    t0 = time.monotonic()
    while not cond():
        dialogs = [s for s in pilot.app.screen_stack if isinstance(s, ErrorDialog)]
        if dialogs:
            raise AssertionError(f"error dialog while waiting for {what}: " + " / ".join(dialogs[0].lines))
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")
        await pilot.pause(0.05)


@pytest.fixture
def cfg(tmp_path):
    return small_config(tmp_path / "data")

