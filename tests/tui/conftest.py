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


def sim_factory(n_frames: int = 40, prerender: int | None = None):
    """open_rig with a small SimRig (the config's ROI is the sim frame size). ``prerender``: the sim cameras
    replay that many frames rendered at arm (a real camera's capture thread waits in the driver, with the
    GIL released; four threads rendering in Python instead slow a long trial's UI down to 1-3 s a key)."""
    from labrig.acquire.rig import open_rig
    from labrig.sim.rig import SimRig

    def factory(config):
        rig = open_rig(config, sim_source=SimRig(seed=0, n_frames=n_frames, width=W, height=H), prerender=prerender)
        plain = rig.recorder
        rig.recorder = lambda **kw: plain(**{"stall_timeout_s": SIM_STALL_S, **kw})   # type: ignore[method-assign]
        return rig
    return factory


SIM_STALL_S = 5.0
"""The TUI tests' recorder stall timeout. The simulated cameras' threads share the test process's GIL with
the TUI and the pilot; a camera silent for 0.5 s (the 250 Hz default) is a fault at a rig, but in a CI run
it was the test process: a 3000-frame trial of test_record_safety ended "camera cam1 stopped delivering
frames: none for 0.5 s after pulse 213" on an idle machine, in the full suite only (session 18). No TUI test
judges a stall; tests/acquire judge the stall detection with their own timeouts."""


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
def busy_process_pilot(monkeypatch):
    """Pilot steps that do not wait a whole second each while the rig's threads run.

    Textual's pilot waits after each key until the *process* looks idle (under 5% CPU), for at most 1 s.
    With a rig open in the test process (emulated triggerbox, simulated cameras, disk writer) it never
    looks idle, so every press and pause took 1 s (a 20-step test: 25 s of waiting). This caps that wait
    at 0.1 s; the tests wait for what they check with :func:`wait_for`, not for the process to be idle."""
    import textual.app
    import textual.pilot
    from textual._wait import wait_for_idle

    async def short(min_sleep: float = 1 / 50, max_sleep: float = 1) -> None:
        await wait_for_idle(min_sleep, min(max_sleep, 0.1))
    monkeypatch.setattr(textual.pilot, "wait_for_idle", short)   # pause()
    monkeypatch.setattr(textual.app, "wait_for_idle", short)     # press(): App._press_keys


@pytest.fixture
def cfg(tmp_path):
    return small_config(tmp_path / "data")



SIDES = ["right", "right", "left", "left"]


def make_trial(data, trial="001", *, n=8, got=None, reason="", rig="simrig", subject="m1", run=None,
               calibration=None, emitted=None):
    """A small trial file (synthetic frames): ``got`` frames of ``n`` captured (all when None); incomplete
    with ``reason`` when given; ``run(TrackingRun)`` fills a tracking run that is stored; returns its path."""
    import numpy as np

    from labrig.conventions import PAWS, paw_side
    from labrig.store.tracks import STATUS, TrackingRun
    from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, write_tracking_run
    cams = [CameraSpec(f"cam{c + 1}", W, H, None, SIDES[c]) for c in range(4)]
    meta = TrialMeta(subject, "2026-01-02", trial, rig, start_time="2026-01-02T10:00:00+00:00")
    w = TrialWriter.create(data / subject / "2026-01-02" / f"{rig}-{trial}.h5", cameras=cams, n_frames=n,
                           rate_hz=250.0, meta=meta, check_disk=False, calibration=calibration)
    got = n if got is None else got
    for f in range(got):
        for c in range(4):
            w.write_frame(c, f, rgb=np.full((H, W, 3), 40 + 10 * f, np.uint8), counter=f + 1,
                          cam_timestamp=f / 250, host_time=f / 250, pulse=f)
    w.set_triggerbox({"pulses_emitted": n if emitted is None else emitted, "n_pulses": n})
    path = w.close(complete=not reason, reason=reason)
    if run is not None:
        tr = TrackingRun.empty(n, 4, camera_names=[c.name for c in cams], method="slic3d")
        for c in range(4):
            for p, paw in enumerate(PAWS):
                if paw_side(paw) == SIDES[c]:
                    tr.xy[:, c, p] = (100.0 + 2 * np.arange(n)[:, None] * (1, 0)) + (40 * p, 60)
                    tr.status[:, c, p] = STATUS["detected"]
                    tr.score[:, c, p] = 0.2
        run(tr)
        write_tracking_run(path, tr)
    return path
