"""A four-camera 2048x700 trial at 250 Hz from the sim backend: dropped frames and save throughput.

Frames are pre-rendered (8 per camera, replayed) so rendering cost does not
count; the triggerbox is the emulator in real time. The trial is buffered in
RAM and saved after the capture (``save_mode="auto"`` picks that at 1.43 GB/s).
Save throughput (debayer + write, in MB/s of RGB written and of raw frames
consumed) is reported next to a plain sequential write of the same number of
bytes to the same disk in the same run. Set LABRIG_BENCH_DIR to choose the disk.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from labrig.acquire.rig import open_rig
from labrig.config import default_config
from labrig.store.trial import TrialMeta

PRERENDER = 8


def _plain_write(path: Path, nbytes: int, block: np.ndarray) -> float:
    t0 = time.perf_counter()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        left = nbytes
        while left > 0:
            n = min(left, block.nbytes)
            os.write(fd, block.data[:n])
            left -= n
        os.fsync(fd)
    finally:
        os.close(fd)
    return time.perf_counter() - t0


def run(quick: bool) -> list[dict]:
    n = 200 if quick else 1000
    rows = []
    with tempfile.TemporaryDirectory(dir=os.environ.get("LABRIG_BENCH_DIR", "."), prefix=".bench-rec-") as d:
        d = Path(d)
        cfg = default_config().model_copy(update={"data_dir": d / "data"})
        block = np.random.default_rng(0).integers(0, 256, 64 << 20, dtype=np.uint8)
        est = 4 * n * 2048 * 700 * 3
        t_before = _plain_write(d / "plain.bin", est, block)   # same bytes as the RGB trial, before it
        (d / "plain.bin").unlink()
        with open_rig(cfg, prerender=PRERENDER, scene_frames=PRERENDER) as rig:
            rec = rig.recorder()
            t0 = time.perf_counter()
            rec.pool.get([(n, c.height, c.width) for c in rig.cameras])   # allocate + first touch
            t_alloc = time.perf_counter() - t0
            s = rec.record(TrialMeta("bench", "bench", f"n{n}", cfg.rig_name), n)
        dropped = s.frames_expected - s.frames_received
        raw_mb = s.raw_bytes / 1e6
        file_bytes = s.path.stat().st_size
        s.path.unlink()
        t_after = _plain_write(d / "plain.bin", file_bytes, block)   # and the trial file's size, after it
        (d / "plain.bin").unlink()
    before, after = est / 1e6 / t_before, file_bytes / 1e6 / t_after
    plain = (before + after) / 2
    note = f"{len(s.cameras)} cams x {n} frames 2048x700 @ {s.rate_hz:.0f} Hz, sim backend, {PRERENDER} pre-rendered"
    rows.append({"benchmark": "record: frames dropped", "value": float(dropped), "unit": "frames",
                 "baseline": "0 expected", "note": note + ("" if s.complete else f"; INCOMPLETE: {s.reason}")})
    rows.append({"benchmark": "record: achieved pulse rate", "value": s.achieved_rate_hz, "unit": "Hz",
                 "baseline": f"{s.rate_hz:.1f} set", "note": f"capture {s.capture_s:.2f} s for "
                 f"{n / s.rate_hz:.2f} s of pulses"})
    rows.append({"benchmark": "record: buffer allocate + first touch", "value": s.raw_bytes / 1e9 / t_alloc
                 if t_alloc > 0 else float("nan"), "unit": "GB/s", "baseline": "",
                 "note": f"{s.raw_bytes / 1e9:.2f} GB in {t_alloc:.1f} s, before the trial"})
    rows.append({"benchmark": "record: save (debayer+write) RGB", "value": s.save_mb_s_rgb, "unit": "MB/s",
                 "baseline": f"plain write {plain:.0f} MB/s",
                 "note": f"{s.rgb_bytes / 1e9:.2f} GB RGB in {s.save_s:.1f} s ({s.save_mode})"})
    rows.append({"benchmark": "record: save (debayer+write) raw in", "value": raw_mb / s.save_s if s.save_s else
                 float("nan"), "unit": "MB/s", "baseline": f"plain write {plain:.0f} MB/s",
                 "note": "raw frames consumed per second of saving"})
    rows.append({"benchmark": "record: plain sequential write, same disk", "value": plain, "unit": "MB/s",
                 "baseline": "", "note": f"mean of {before:.0f} MB/s before and {after:.0f} MB/s after the trial "
                 f"({file_bytes / 1e9:.2f} GB each, + fsync)"})
    return rows


if __name__ == "__main__":
    import sys
    for r in run("--quick" in sys.argv):
        print(f"{r['benchmark']:45s} {r['value']:10.2f} {r['unit']:7s} {r['baseline']:24s} {r['note']}")
