"""Turnaround of a four-camera 2048x700 trial at 250 Hz: last pulse -> raw safe on disk -> RGB ready.

The sim backend replays 8 pre-rendered frames per camera; the triggerbox is
the emulator in real time. Raw frames go to the trial file during capture
(O_DIRECT); RGB is debayered from the file after the capture (save mode
"after", what ``auto`` picks at 1.43 GB/s). Reported next to the disk's plain
sequential O_DIRECT write measured in the same run (``measure_write_speed``,
1 GiB): the ratio says how close saving gets to the disk. Trial sizes: RGB
(raw dropped after debayering), raw-only, and Blosc2-LZ4 / Zstd compressed
RGB measured on 40 frames of the same trial (hdf5plugin, read back with
h5py). (c) last pulse -> tracked: the trial (calibrated, its init file from
the scene's frame-0 truth, as a user's clicks) is handed to the lab worker in
this process (``track_store_now``: scan, claim, track with the full method,
store the run), timed from the moment RGB is ready; the replayed 8-frame loop
makes the paws jump back every 8 frames, so the tracker's recovery runs more
often than on a real trial. Set LABRIG_BENCH_DIR to choose the disk; the
trial is deleted at once.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from labrig.acquire.rig import open_rig
from labrig.config import default_config
from labrig.demo import init_rows
from labrig.service.worker import track_store_now
from labrig.store.diskio import measure_write_speed
from labrig.store.trial import TrialMeta, open_trial
from labrig.sim.backend import scene_for_config

PRERENDER = 8


def _compressed(path: Path, frames: np.ndarray) -> list[tuple[str, float, float]]:
    """(filter, bytes per frame, MB/s of RGB written) for compressed chunked RGB datasets."""
    try:
        import h5py
        import hdf5plugin
    except ImportError:
        return []
    out = []
    for name, filt in (("blosc2-lz4", hdf5plugin.Blosc2(cname="lz4", clevel=5, filters=hdf5plugin.Blosc2.SHUFFLE)),
                       ("zstd-1", hdf5plugin.Zstd(clevel=1))):
        p = path / f"{name}.h5"
        t0 = time.perf_counter()
        with h5py.File(p, "w") as f:
            d = f.create_dataset("rgb", shape=frames.shape, dtype=np.uint8, chunks=(1, 64, 256, 3), **filt)
            for k in range(len(frames)):
                d[k] = frames[k]
        fd = os.open(p, os.O_RDONLY)
        os.fsync(fd)
        os.close(fd)
        dt = time.perf_counter() - t0
        with h5py.File(p, "r") as f:
            assert np.array_equal(f["rgb"][len(frames) // 2], frames[len(frames) // 2])   # lossless, readable
        out.append((name, p.stat().st_size / len(frames), frames.nbytes / 1e6 / dt))
        p.unlink()
    return out


def _warm_worker(rig, cfg, scene) -> None:
    """Record, track and delete a 16-frame trial: compiles the tracker's kernels in this process."""
    from labrig.store.trial import trial_path
    meta = TrialMeta("bench", "bench", "warmup", cfg.rig_name)
    tp = trial_path(cfg.data_dir, meta)
    tp.parent.mkdir(parents=True, exist_ok=True)
    init = tp.with_name(f"{tp.stem}.init.csv")
    init.write_text(init_rows(scene.truth.uv, scene.camera_names, scene.sides, np.random.default_rng(0)))
    s = rig.recorder(save_mode="after").record(meta, 16)
    track_store_now(cfg.data_dir)
    s.path.unlink()
    init.unlink()


def run(quick: bool) -> list[dict]:
    n = 200 if quick else 1000
    rows = []
    with tempfile.TemporaryDirectory(dir=os.environ.get("LABRIG_BENCH_DIR", "."), prefix=".bench-turn-") as d:
        d = Path(d)
        plain = measure_write_speed(d, nbytes=1 << 30)
        cfg = default_config().model_copy(update={"data_dir": d / "data"})
        scene = scene_for_config(cfg, scene_frames=PRERENDER)
        (d / "cal.json").write_text(scene.calibration.to_json())
        cfg = cfg.model_copy(update={"calibration": d / "cal.json"})
        meta = TrialMeta("bench", "bench", f"n{n}", cfg.rig_name)
        (d / "data").mkdir()
        with open_rig(cfg, sim_source=scene, prerender=PRERENDER) as rig:
            from labrig.store.trial import trial_path
            tp = trial_path(cfg.data_dir, meta)
            tp.parent.mkdir(parents=True, exist_ok=True)
            tp.with_name(f"{tp.stem}.init.csv").write_text(
                init_rows(scene.truth.uv, scene.camera_names, scene.sides, np.random.default_rng(0)))
            _warm_worker(rig, cfg, scene)       # a running lab worker has its tracker compiled already
            s = rig.recorder(save_mode="after").record(meta, n)
            t_rgb = time.perf_counter()
            outcomes = track_store_now(cfg.data_dir)
            tracked_s = s.rgb_ready_s + (time.perf_counter() - t_rgb)
            rgb_size = s.path.stat().st_size
            with open_trial(s.path) as r:
                sample = np.stack([r.rgb(0, k) for k in range(min(40, n))])
            s.path.unlink()
            s2 = rig.recorder(save_mode="after").record(TrialMeta("bench", "bench", f"raw{n}", cfg.rig_name),
                                                         min(n, 200), store_rgb=False, store_raw=True)
            raw_size = s2.path.stat().st_size * n / min(n, 200)
            s2.path.unlink()
        comp = _compressed(d, sample)
    dropped = s.frames_expected - s.frames_received
    raw_gb = s.raw_bytes / 1e9
    rgb_gb = s.rgb_bytes / 1e9
    note = f"{len(s.cameras)} cams x {n} frames 2048x700 @ {s.rate_hz:.0f} Hz, sim backend ({PRERENDER} pre-rendered)"
    rows.append({"benchmark": "turnaround: frames dropped", "value": float(dropped), "unit": "frames",
                 "baseline": "0 expected", "note": note + ("" if s.complete else f"; INCOMPLETE: {s.reason}")})
    backlog_s = max(0.0, raw_gb * 1e9 / plain - n / s.rate_hz)     # raw not writable during the capture
    rows.append({"benchmark": "turnaround: (a) last pulse -> raw safe on disk", "value": s.raw_safe_s, "unit": "s",
                 "baseline": f"target < 1 s; disk-bound {backlog_s:.1f} s",
                 "note": f"{raw_gb:.2f} GB raw written during the capture (O_DIRECT) at {raw_gb / (n / s.rate_hz):.2f}"
                         f" GB/s needed; at the plain write speed {backlog_s:.1f} s would remain after the last "
                         f"pulse (ratio {s.raw_safe_s / backlog_s if backlog_s else float('nan'):.2f}x)"})
    t_plain_rgb = (rgb_gb + raw_gb) * 1e9 / plain     # write RGB + read raw back, at the plain speed
    rows.append({"benchmark": "turnaround: (b) last pulse -> RGB ready", "value": s.rgb_ready_s, "unit": "s",
                 "baseline": f"plain write of the RGB {rgb_gb * 1e9 / plain:.1f} s",
                 "note": f"{rgb_gb:.2f} GB RGB; ratio to a plain write of the same bytes "
                         f"{s.rgb_ready_s / (rgb_gb * 1e9 / plain):.2f}x; raw read back + RGB written at "
                         f"the plain speed would be {t_plain_rgb:.1f} s"})
    done = [o for o in outcomes if o.outcome == "tracked"]
    rows.append({"benchmark": "turnaround: (c) last pulse -> trial tracked", "value": tracked_s, "unit": "s",
                 "baseline": f"(b) {s.rgb_ready_s:.1f} s",
                 "note": (f"lab worker in this process, full method, {n} frames: run stored"
                          if done else f"NOT TRACKED: {[(o.outcome, o.message) for o in outcomes]}")})
    rows.append({"benchmark": "turnaround: plain sequential write, same disk", "value": plain / 1e6,
                 "unit": "MB/s", "baseline": "", "note": "measure_write_speed: 1 GiB O_DIRECT + fsync, same run"})
    per_frame = len(s.cameras) * n
    rows.append({"benchmark": "turnaround: trial size, RGB (raw dropped)", "value": rgb_size / 1e9, "unit": "GB",
                 "baseline": "", "note": f"{rgb_size / per_frame / 1e6:.2f} MB per camera frame"})
    rows.append({"benchmark": "turnaround: trial size, raw only", "value": raw_size / 1e9, "unit": "GB",
                 "baseline": f"RGB {rgb_size / 1e9:.2f} GB", "note": f"scaled from {min(n, 200)} frames; "
                 "RGB is debayered on read"})
    for name, per, mbs in comp:
        rows.append({"benchmark": f"turnaround: RGB size, {name} (lossless)", "value": per * per_frame / 1e9,
                     "unit": "GB", "baseline": f"RGB {rgb_size / 1e9:.2f} GB",
                     "note": f"{rgb_size / per_frame / per:.2f}x smaller, written at {mbs:.0f} MB/s (1 thread, h5py) "
                             f"on 40 sim frames"})
    return rows


if __name__ == "__main__":
    import sys
    for r in run("--quick" in sys.argv):
        print(f"{r['benchmark']:50s} {r['value']:10.3f} {r['unit']:6s} {r['baseline']:28s} {r['note']}")
