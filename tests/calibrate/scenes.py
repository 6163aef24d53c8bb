"""Seed clicks on simulated Lego scenes (labrig.sim.lego_scenes) drawn as benchmarks/calibrate_objects.py draws them."""
from __future__ import annotations

import numpy as np


def benchmark_seeds(sc, cam: int, rng_seed):
    """(truth, seeds (25, 2)) of camera cam as the benchmark draws them (6 whole balls, 1.5 px off)."""
    rng = np.random.default_rng(rng_seed)
    for c in range(cam + 1):
        t = sc.truth(c)
        ids = rng.choice(np.flatnonzero(t["full"]), 6, replace=False)
        noise = rng.normal(0, 1.5, (6, 2))
        rng.normal(0, 1, (25, 2))                       # the benchmark's baseline noise
    seeds = np.full((25, 2), np.nan)
    seeds[ids] = t["uv"][ids] + noise
    return t, seeds
