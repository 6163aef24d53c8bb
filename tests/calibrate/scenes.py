"""Seed clicks on simulated Lego scenes (labrig.sim.lego_scenes) drawn as benchmarks/calibrate_objects.py draws them."""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.calibrate.finding import find_markers_scaled
from labrig.sim.lego_scenes import random_scene


def resized(seed: int, px: float):
    """Tuning scene ``seed`` with its balls resized to look about px across (as the benchmark's sized)."""
    sc = random_scene(seed)
    px_per_mm = float(np.median(sc.truth(0)["diameter_px"])) / sc.ball_diameter
    return dataclasses.replace(sc, ball_diameter=px / px_per_mm)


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


def search_camera(sc, cam: int, rng_seed, **kw):
    """One camera's whole marker search from the benchmark's seeds: (share of whole balls used, errors (px)
    of the used markers more than 1.5 px off)."""
    t, seeds = benchmark_seeds(sc, cam, rng_seed)
    uv, _, _ = find_markers_scaled(sc.render(cam), sc.object_points, seeds, **kw)
    used = np.all(np.isfinite(uv), axis=1)
    err = np.linalg.norm(uv - t["uv"], axis=1)
    return float(used[t["full"]].mean()), err[used & (err > 1.5)]
