"""Plain-video encoders for ``labrig export --format video``: quality, size and speed.

Frames: simulated-rig renders (2048x700 RGB, camera 1, sim seed 0, debayered
as a trial stores them). Each encoder writes the same frames through PyAV at
250 fps; the file is decoded again with OpenCV (as DeepLabCut and SLEAP read
videos) and compared with the source: PSNR over all frames and the largest
pixel difference. Speed is encode frames per second of CPU time (this
process), so it is "per core" on a shared machine; the baseline is the raw
RGB copy (the floor every encoder pays), and the size baseline the raw bytes.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from labrig.export.video import CODECS, encode_frames, have_pyav, read_video
from labrig.sim.rig import SimRig


def _frames(n: int) -> list[np.ndarray]:
    from labrig.bayer import debayer
    rig = SimRig(seed=0, n_frames=max(n, 10))
    return [debayer(rig.render_bayer(0, f), rig.bayer) for f in range(n)]


def _psnr(a: list[np.ndarray], b: list[np.ndarray]) -> tuple[float, int]:
    mse = np.mean([np.mean((x.astype(np.float64) - y[:x.shape[0], :x.shape[1]]) ** 2) for x, y in zip(a, b)])
    worst = max(int(np.abs(x.astype(np.int16) - y[:x.shape[0], :x.shape[1]]).max()) for x, y in zip(a, b))
    return (float("inf") if mse == 0 else float(10 * np.log10(255 ** 2 / mse))), worst


def run(quick: bool) -> list[dict]:
    if not have_pyav():
        return [{"benchmark": "video encoders", "value": "skipped", "unit": "", "baseline": "",
                 "note": "PyAV not installed (pip install av)"}]
    n = 20 if quick else 100
    frames = _frames(n)
    h, w = frames[0].shape[:2]
    raw_mb = n * frames[0].nbytes / 1e6
    c0 = time.process_time()
    for f in frames:
        f.copy()
    copy_fps = n / max(time.process_time() - c0, 1e-9)
    rows = []
    with tempfile.TemporaryDirectory(prefix="labrig-bench-export-") as tmp:
        for name, codec in CODECS.items():
            path = Path(tmp) / f"v{codec.ext}"
            c0 = time.process_time()
            encode_frames(path, frames, rate_hz=250.0, width=w, height=h, codec=name)
            fps = n / max(time.process_time() - c0, 1e-9)
            back, _ = read_video(path)
            psnr, worst = _psnr(frames, back)
            mb = path.stat().st_size / 1e6
            rows.append({"benchmark": f"video {name} ({codec.codec} {codec.pix_fmt}) encode", "value": round(fps, 1),
                         "unit": "frames/s/core", "baseline": f"RGB copy {copy_fps:.0f} frames/s/core",
                         "note": f"{w}x{h}, {n} sim frames"})
            rows.append({"benchmark": f"video {name} quality", "value": round(psnr, 2) if np.isfinite(psnr) else "lossless",
                         "unit": "dB PSNR", "baseline": "",
                         "note": f"max |diff| {worst} DN; {len(back)}/{n} frames decoded by OpenCV"})
            rows.append({"benchmark": f"video {name} size", "value": round(1000 * mb / n, 1), "unit": "kB/frame",
                         "baseline": f"raw RGB {1000 * raw_mb / n:.0f} kB/frame", "note": f"ratio {raw_mb / mb:.1f}x"})
    return rows
