"""Simulated trials recorded into a lab store, as a rig would: real recorder, sim cameras, a calibration.

Used by the service tests and benchmarks/bench_worker.py. Each trial goes
through ``Recorder.record`` (which drops the "trial saved" note in the store's
inbox); the init file a user would click is written beside it *before* the
recording, as a lab's init template would be (the service's periodic scan
would find a later one too).
"""
from __future__ import annotations

import threading
from pathlib import Path

import numpy as np

W, H = 480, 180


def record_trial(store: Path, name: str, *, seed: int = 3, frames: int = 40, width: int = W,
                 height: int = H, subject: str = "m1", session: str = "s1", init: bool = True) -> Path:
    from labrig.acquire.rig import open_rig
    from labrig.config import default_config
    from labrig.demo import init_rows
    from labrig.sim.rig import SimRig
    from labrig.store.trial import TrialMeta, trial_path

    sim = SimRig(seed=seed, n_frames=frames, width=width, height=height)
    cal = Path(store).parent / f"cal-{width}x{height}-{seed}.json"
    if not cal.exists():
        cal.write_text(sim.calibration.to_json())
    cfg = default_config().model_copy(update={"data_dir": Path(store), "calibration": cal})
    cams = [c.model_copy(update={"roi": c.roi.model_copy(update={"width": width, "height": height})})
            for c in cfg.cameras]
    cfg = cfg.model_copy(update={"cameras": cams})
    meta = TrialMeta(subject=subject, session=session, trial=name, rig=cfg.rig_name, operator="test")
    path = trial_path(cfg.data_dir, meta)
    if init:
        path.parent.mkdir(parents=True, exist_ok=True)
        rows = init_rows(sim.truth.uv, sim.camera_names, sim.sides, np.random.default_rng(seed))
        path.with_name(f"{path.stem}.init.csv").write_text(rows)
    with open_rig(cfg, sim_source=sim, prerender=frames) as rig:
        summary = rig.recorder().record(meta, frames, cancel=threading.Event())
    assert summary.complete, summary.reason   # noqa: S101 - a test helper
    return Path(summary.path)


def write_sim_trial(path: Path, *, seed: int, frames: int, width: int = W, height: int = H,
                    meta=None, init: bool = True, recorded: bool = False) -> Path:
    """A calibrated trial of a SimRig written straight with TrialWriter (no recorder: fast), and, with
    *init*, its init file from the scene's frame-0 truth. *recorded*: the frames as the recorder stores
    them (noisy Bayer, debayered) instead of the clean render."""
    from labrig.conventions import PAWS
    from labrig.sim.rig import SimRig
    from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter

    rig = SimRig(seed=seed, n_frames=frames, width=width, height=height)
    cams = [CameraSpec(n, width, height, bayer=None, side=s) for n, s in zip(rig.camera_names, rig.sides)]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    w = TrialWriter.create(path, cameras=cams, n_frames=frames, rate_hz=250.0,
                           meta=meta or TrialMeta("bench", "s1", path.stem, "sim"),
                           calibration=rig.calibration, check_disk=False)
    render = rig.render_recorded if recorded else rig.render_rgb
    for f in range(frames):
        for c in range(4):
            w.write_frame(c, f, rgb=render(c, f), counter=f + 1, cam_timestamp=f / 250, host_time=f / 250,
                          pulse=f)
    out = Path(w.close())
    if init:
        rows = ["camera,paw,frame,x,y"]
        for c in range(4):
            for p, paw in enumerate(PAWS):
                if paw.endswith(rig.sides[c]):
                    x, y = rig.truth.uv[0, c, p]
                    rows.append(f"{rig.camera_names[c]},{paw},0,{x:.2f},{y:.2f}")
        out.with_name(f"{out.stem}.init.csv").write_text("\n".join(rows) + "\n")
    return out
