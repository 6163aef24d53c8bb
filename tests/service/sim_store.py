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
