"""Trial-file write and read throughput against a plain sequential file write of the same bytes."""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, open_trial

W, H = 2048, 700


def _plain_write(path: Path, frames: np.ndarray, n: int) -> float:
    t0 = time.perf_counter()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        for i in range(n):
            os.write(fd, frames[i % len(frames)])
        os.fsync(fd)
    finally:
        os.close(fd)
    return time.perf_counter() - t0


def _trial_write(path: Path, frames: np.ndarray, n: int, rgb: bool) -> float:
    meta = TrialMeta("bench", "bench", path.stem, "bench")
    t0 = time.perf_counter()
    w = TrialWriter.create(path, cameras=[CameraSpec("cam1", W, H)], n_frames=n, rate_hz=250, meta=meta,
                           store_rgb=rgb, store_raw=not rgb)
    for i in range(n):
        f = frames[i % len(frames)]
        if rgb:
            w.write_frame(0, i, rgb=f, pulse=i, counter=i)
        else:
            w.write_frame(0, i, raw=f, pulse=i, counter=i)
    w.close()
    return time.perf_counter() - t0


def run(quick: bool) -> list[dict]:
    n = 200 if quick else 1000
    rng = np.random.default_rng(0)
    raw = rng.integers(0, 256, (8, H, W), dtype=np.uint8)
    rgb = rng.integers(0, 256, (4, H, W, 3), dtype=np.uint8)
    rows = []
    with tempfile.TemporaryDirectory(dir=os.environ.get("LABRIG_BENCH_DIR", "."), prefix=".bench-") as d:
        d = Path(d)
        for label, frames, is_rgb in (("raw", raw, False), ("rgb", rgb, True)):
            nbytes = frames[0].nbytes * n
            # Alternate plain and trial writes and keep the best of each. Each file is
            # deleted before the next write, so both sides write into page-cache memory
            # freed by the previous one (first-touch memory is slow on this VM).
            t_plain, t_trial = [], []
            for rep in range(3):
                t_plain.append(_plain_write(d / f"plain_{label}.bin", frames, n))
                (d / f"plain_{label}.bin").unlink()
                t_trial.append(_trial_write(d / f"trial_{label}.h5", frames, n, is_rgb))
                if rep < 2:
                    (d / f"trial_{label}.h5").unlink()
            t_plain, t_trial = min(t_plain), min(t_trial)
            plain = nbytes / t_plain / 1e6
            trial = nbytes / t_trial / 1e6
            rows.append({"benchmark": f"write {n} {label} frames 2048x700 (trial file)", "value": trial,
                         "unit": "MB/s", "baseline": f"plain write {plain:.0f} MB/s",
                         "note": f"{100 * trial / plain:.0f}% of plain (target >= 80% for raw); incl. fsync"})
            if is_rgb:
                with open_trial(d / f"trial_{label}.h5") as r:
                    k = 2000 if not quick else 500
                    ys = rng.integers(0, H - 80, k)
                    xs = rng.integers(0, W - 140, k)
                    fs = rng.integers(0, n, k)
                    t0 = time.perf_counter()
                    for f, y, x in zip(fs, ys, xs):
                        r.crop(0, int(f), int(y), int(y) + 80, int(x), int(x) + 140)
                    dt = time.perf_counter() - t0
                    t0 = time.perf_counter()
                    for f in fs[:100]:
                        r.rgb(0, int(f))
                    dtf = time.perf_counter() - t0
                rows.append({"benchmark": "read 140x80 RGB crops (random frame/position)", "value": k / dt,
                             "unit": "crops/s", "baseline": "",
                             "note": f"{1e3 * dt / k:.3f} ms per crop, page cache warm"})
                rows.append({"benchmark": "read whole RGB frames", "value": 100 * rgb[0].nbytes / dtf / 1e6,
                             "unit": "MB/s", "baseline": "", "note": f"{1e3 * dtf / 100:.2f} ms per frame"})
            (d / f"trial_{label}.h5").unlink()
    return rows
