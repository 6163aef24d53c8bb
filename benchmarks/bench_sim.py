"""Simulated-rig render speed: 2048x700 Bayer frames per second per core (target >= 50).

Measured as CPU time of this process (``time.process_time``) with OpenCV held
to one thread, so the figure is "per core" even on a shared, busy machine;
wall-clock rates are reported beside it. The baseline is a plain copy of one
RGB frame plus its Bayer mosaic, the floor any renderer pays.
"""
from __future__ import annotations

import time

import cv2
import numpy as np

from labrig.sim.rig import SimRig
from labrig.sim.sensor import mosaic


def _rate(fn, n: int) -> tuple[float, float]:
    fn(0)                                                     # warm-up (lazy views, noise bank)
    c0, w0 = time.process_time(), time.perf_counter()
    for i in range(n):
        fn(i)
    return n / max(time.process_time() - c0, 1e-9), n / max(time.perf_counter() - w0, 1e-9)


def run(quick: bool) -> list[dict]:
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        n = 40 if quick else 250
        rig = SimRig(seed=0, n_frames=1000)
        for c in range(4):
            rig.view(c)
        rows = []
        ref = rig.render_rgb(0, 0)
        base_cpu, _ = _rate(lambda i: mosaic(ref.copy(), "RGGB"), n)
        cpu, wall = _rate(lambda i: rig.render_bayer(i % 4, (7 * i) % rig.n_frames), n)
        rows.append({"benchmark": "sim render_bayer 2048x700 (4 cameras)", "value": round(cpu, 1), "unit": "frames/s/core",
                     "baseline": f"copy+mosaic {base_cpu:.0f} frames/s/core",
                     "note": f"target >= 50; wall {wall:.0f} frames/s on this machine"})
        cpu, wall = _rate(lambda i: rig.render_rgb(i % 4, (7 * i) % rig.n_frames), n)
        rows.append({"benchmark": "sim render_rgb 2048x700", "value": round(cpu, 1), "unit": "frames/s/core",
                     "baseline": "", "note": f"wall {wall:.0f} frames/s"})
        blur = SimRig(seed=0, n_frames=1000, motion_blur=True)
        for c in range(4):
            blur.view(c)
        cpu, _ = _rate(lambda i: blur.render_bayer(i % 4, (7 * i) % blur.n_frames), max(n // 5, 8))
        rows.append({"benchmark": "sim render_bayer with motion blur", "value": round(cpu, 1), "unit": "frames/s/core",
                     "baseline": "", "note": "animal box re-rendered at 3 instants, averaged"})
        t0 = time.process_time()
        SimRig(seed=1, n_frames=1000).truth
        rows.append({"benchmark": "sim ground truth, 1000 frames x 4 cameras", "value": round(time.process_time() - t0, 3),
                     "unit": "s", "baseline": "", "note": "gait + poses + projections + visibility + events"})
        return rows
    finally:
        cv2.setNumThreads(threads)


if __name__ == "__main__":
    for r in run(quick=True):
        print(r)
