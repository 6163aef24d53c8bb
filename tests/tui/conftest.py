"""Fixtures of the terminal-UI tests: a small simulated rig (512x176 frames) and a temporary data dir."""
from __future__ import annotations

import asyncio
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


def write_sim_trial(path, sim, n_frames: int, calibration=None):
    """A trial file of the simulated rig's frames (what the recorder would store), for layout tests."""
    from labrig.acquire.debayer import debayer
    from labrig.trial import CameraSpec, TrialMeta, TrialWriter
    cams = [CameraSpec(n, sim.width, sim.height, "RGGB", s) for n, s in zip(sim.camera_names, sim.sides)]
    meta = TrialMeta("m1", "2026-01-02", "001", "simrig", start_time="2026-01-02T10:00:00+00:00")
    w = TrialWriter.create(path, cameras=cams, n_frames=n_frames, rate_hz=sim.rate_hz, meta=meta,
                           calibration=calibration, check_disk=False)
    for f in range(n_frames):
        for c in range(len(cams)):
            w.write_frame(c, f, rgb=debayer(sim.render_bayer(c, f), "RGGB"), counter=f + 1,
                          cam_timestamp=f / sim.rate_hz, host_time=f / sim.rate_hz, pulse=f)
    return w.close()


def truth_run(sim, n_frames: int):
    """A TrackingRun holding the simulator's ground truth: detected where visible, else remapped."""
    import numpy as np

    from labrig.tracks import STATUS, TrackingRun
    t = sim.truth
    run = TrackingRun.empty(n_frames, len(sim.camera_names), camera_names=sim.camera_names, method="truth",
                            created="2026-01-02T10:00:00+00:00")
    from labrig.conventions import PAWS, paw_side
    own = np.array([[paw_side(p) == side for p in PAWS] for side in sim.sides])      # (C, P)
    run.xy[:] = np.where(own[None, :, :, None], t.uv[:n_frames], np.nan)
    run.status[:] = np.where(own[None], np.where(t.visible[:n_frames], STATUS["detected"], STATUS["remapped"]),
                             STATUS["lost"])
    run.score[:] = np.where(own[None] & t.visible[:n_frames], 0.1, 0.9)
    run.xyz[:] = t.xyz[:n_frames]
    return run
