"""Tiny trials recorded into a lab store through the real recorder (sim cameras, triggerbox emulator).

Four 256x96 cameras with a calibration file in the rig config (so each trial
carries it, as on a calibrated rig), frames from tests.acquire.helpers'
TinySource: fast enough for tests that record several trials.
"""
from __future__ import annotations

import threading
from pathlib import Path

from labrig.acquire.rig import open_rig
from labrig.config import ROI, default_config
from labrig.store.trial import TrialMeta, trial_path
from tests.acquire.helpers import TinySource
from tests.export import synth

INIT = "camera,paw,frame,x,y\ncam1,LF,0,10,10\n"


def store_config(store: Path):
    store = Path(store)
    cal = store.parent / "rig-calibration.json"
    if not cal.exists():
        cal.write_text(synth.calibration().to_json())
    cfg = default_config()
    for c in cfg.cameras:
        c.roi = ROI(width=synth.W, height=synth.H)
    return cfg.model_copy(update={"data_dir": store, "calibration": cal})


def record(store: Path, names, frames: int = 40, init: bool = True, session: str = "s1") -> list[Path]:
    """Record one trial per name into *store* (init CSV written first when *init*); returns the paths."""
    cfg = store_config(store)
    out = []
    with open_rig(cfg, sim_source=TinySource(synth.W, synth.H)) as rig:
        for name in names:
            meta = TrialMeta("m1", session, name, cfg.rig_name, operator="test")
            path = trial_path(cfg.data_dir, meta)
            if init:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.with_name(f"{path.stem}.init.csv").write_text(INIT)
            s = rig.recorder().record(meta, frames, cancel=threading.Event())
            assert s.complete, s.reason   # noqa: S101 - a test helper
            out.append(Path(s.path))
    return out
