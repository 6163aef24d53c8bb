"""Batch tracking throughput (labrig.track.batch) and export speed (labrig.export).

Batch: a session of small simulated trials (SimRig at 640x220, a few tens of
frames, trial files written with TrialWriter) tracked with the real tracker
(labrig.track.pipeline.track_trial, method full with the shipped templates)
in 1 and 2 worker processes; the tracker's windows are paw-sized whatever the
frame size, so 640x220 frames cost what 2048x700 ones do except for file I/O. Reported as
four-camera frames per second and extrapolated to 1000-frame trials per
hour; the 2-worker figure is compared with the 1-worker one measured in the
same run (this machine has 2 cores shared with others, so absolute figures
drift). The paper: 1267 s per 1000-frame trial = 2.8 trials/h.

Export: the time to write each format for a 1000-frame, 4-camera run.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from labrig.conventions import PAWS


def _session(root: Path, n_trials: int, n_frames: int) -> None:
    from labrig.store.trial import TrialMeta
    from tests.service.sim_store import write_sim_trial
    for k in range(n_trials):
        write_sim_trial(root / f"sim-t{k}.h5", seed=k, frames=n_frames, width=640, height=220,
                        meta=TrialMeta("bench", "bench", f"t{k}", "sim"))


def _batch_rows(quick: bool) -> list[dict]:
    from labrig.track import batch
    n_trials, n_frames = (2, 15) if quick else (4, 60)
    rows, fps = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        warm = Path(tmp) / "warm"                    # JIT compilation and imports outside the timing
        warm.mkdir()
        _session(warm, 1, 3)
        batch.track_session(warm, workers=1, options={"method": "full"})
        for workers in (1, 2):
            root = Path(tmp) / f"w{workers}"
            root.mkdir()
            _session(root, n_trials, n_frames)
            t0 = time.perf_counter()
            rep = batch.track_session(root, workers=workers, options={"method": "full"})
            dt = time.perf_counter() - t0
            bad = [r.message for r in rep.results if r.outcome != "tracked"]
            if bad:
                raise RuntimeError(f"batch failed: {bad[:2]}")
            fps[workers] = n_trials * n_frames / dt
            rows.append({"benchmark": f"batch track, {workers} worker(s)", "value": fps[workers],
                         "unit": "4-cam frames/s",
                         "baseline": "" if workers == 1 else f"{fps[1]:.1f} with 1 worker",
                         "note": f"{n_trials} trials x {n_frames} frames, full, 640x220; "
                                 f"= {3600 * fps[workers] / 1000:.1f} 1000-frame trials/h (paper: 2.8)"})
    return rows


def _export_rows(quick: bool) -> list[dict]:
    from labrig.export.dlc import write_dlc
    from labrig.export.dltdv import write_dltdv
    from labrig.export.gait import write_gait
    from labrig.export.tidy import write_tidy
    from labrig.store.tracks import TrackingRun
    F = 1000
    rng = np.random.default_rng(0)
    run = TrackingRun.empty(F, 4, camera_names=["cam1", "cam2", "cam3", "cam4"])
    run.xy[:] = rng.uniform(0, 700, run.xy.shape)
    run.status[:] = 1
    run.score[:] = rng.uniform(0, 1, run.score.shape)
    t = np.arange(F) / 250.0
    run.xyz[..., 0] = 20 * np.sin(2 * np.pi * 4 * t)[:, None]
    run.xyz[..., 2] = np.clip(5 * np.sin(2 * np.pi * 4 * t), 0, None)[:, None] + 1.5
    run.residual[:] = 1.0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, fn in (("tidy", lambda d: write_tidy(run, d)), ("dltdv", lambda d: write_dltdv(run, d)),
                         ("dlc", lambda d: write_dlc(run, d)),
                         ("gait", lambda d: write_gait(run.xyz, 250.0, Path(d) / "g.png"))):
            t0 = time.perf_counter()
            fn(Path(tmp) / name)
            rows.append({"benchmark": f"export {name}", "value": time.perf_counter() - t0, "unit": "s",
                         "baseline": "", "note": "1000 frames x 4 cameras x 4 paws"})
    return rows


def run(quick: bool) -> list[dict]:
    return _export_rows(quick) + _batch_rows(quick)


if __name__ == "__main__":
    for r in run(quick=True):
        print(r)
