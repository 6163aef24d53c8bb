"""Calibration figures: marker finding on held-out varied objects (benchmarks/calibrate_objects.py),
reconstruction speed (target >= 100,000 points/s) and fit accuracy.

Speed is compared with a baseline measured in the same run: the per-point
loop of the paper's code (np.linalg.lstsq on the 2n x 3 system of each point).
Accuracy figures use the simulated rig (labrig.sim.SimRig) when it is
available, else synthetic pinhole cameras built here from K, R, t.
"""
from __future__ import annotations

import importlib.util
import time
from pathlib import Path

import numpy as np

from labrig.geometry.dlt import dlt_from_camera_matrix, project, reconstruct
from labrig.geometry.fit import fit_dlt, leave_one_out, marker_errors, rms_residual


def _rig():
    """(coefs (C, 11), object points (M, 3), source name)."""
    try:
        from labrig.sim import SimRig
    except ImportError:
        try:
            from labrig.sim.rig import SimRig
        except ImportError:
            SimRig = None
    if SimRig is not None:
        rig = SimRig(seed=0)
        return np.array([c.dlt for c in rig.cameras]), np.asarray(rig.lego_points, float), "SimRig(seed=0)"
    K = np.array([[1800.0, 0, 1024], [0, 1800.0, 350], [0, 0, 1]])
    coefs = []
    for cx, cy in ((-80, -420), (220, -420), (-80, 460), (220, 460)):
        c = np.array([cx, cy, 110.0])
        z = np.array([60.0, 20, 20]) - c
        z /= np.linalg.norm(z)
        x = np.cross(z, [0, 0, 1.0])
        x /= np.linalg.norm(x)
        R = np.stack([x, np.cross(z, x), z])
        coefs.append(dlt_from_camera_matrix(K @ np.c_[R, -R @ c]))
    i, j = np.divmod(np.arange(25), 5)
    obj = np.stack([32.0 * i, 12.0 * j, 9.6 * ((i + j) % 3) + 3.2], axis=1)
    return np.array(coefs), obj, "synthetic cameras"


def _objects(quick: bool) -> list[dict]:
    """Rows of benchmarks/calibrate_objects.py (marker finding on held-out varied objects)."""
    spec = importlib.util.spec_from_file_location("calibrate_objects", Path(__file__).with_name("calibrate_objects.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.run(quick)


def _loop_reconstruct(L, uv):
    out = np.full((len(uv), 3), np.nan)
    for k, pt in enumerate(uv):
        rows, rhs = [], []
        for c in range(len(L)):
            u, v = pt[c]
            if np.isfinite(u):
                rows += [u * L[c, 8:11] - L[c, 0:3], v * L[c, 8:11] - L[c, 4:7]]
                rhs += [L[c, 3] - u, L[c, 7] - v]
        if len(rows) >= 4:
            out[k] = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]
    return out


def run(quick: bool) -> list[dict]:
    L, obj, src = _rig()
    rng = np.random.default_rng(0)
    n = 50_000 if quick else 1_000_000
    lo, hi = obj.min(axis=0) - 20, obj.max(axis=0) + 20
    X = rng.uniform(lo, hi, (n, 3))
    uv = project(L, X) + rng.normal(0.0, 0.5, (n, L.shape[0], 2))
    uv[rng.random((n, L.shape[0])) < 0.2] = np.nan
    reconstruct(L, uv[:1000])
    t0 = time.perf_counter()
    reconstruct(L, uv)
    rate = n / (time.perf_counter() - t0)
    nb = 2000
    t0 = time.perf_counter()
    _loop_reconstruct(L, uv[:nb])
    base = nb / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    project(L, X)
    prate = n / (time.perf_counter() - t0)

    true_uv = np.swapaxes(project(L, obj), 0, 1)                       # (C, M, 2)
    exact = float(max(np.abs(marker_errors(fit_dlt(obj, u), obj, u)).max() for u in true_uv))
    rms, sig, e3, flagged_ok = [], [], [], 0
    trials = 5 if quick else 50
    for _ in range(trials):
        noisy = true_uv + rng.normal(0.0, 0.5, true_uv.shape)
        fits = np.array([fit_dlt(obj, u) for u in noisy])
        errs = [marker_errors(f, obj, u) for f, u in zip(fits, noisy)]
        rms += [rms_residual(e) for e in errs]
        sig += [rms_residual(e, 11) for e in errs]
        xyz = reconstruct(fits, np.swapaxes(noisy, 0, 1))[0]
        e3.append(np.sqrt(np.mean(np.sum((xyz - obj) ** 2, axis=1))))
        m = int(rng.integers(len(obj)))
        bad = noisy[0].copy()
        bad[m] += 5.0 * np.array([0.6, 0.8])
        flagged_ok += list(np.flatnonzero(leave_one_out(obj, bad)["flagged"])) == [m]
    return _objects(quick) + [
        {"benchmark": "calibrate: reconstruct (4 cams, 20% missing)", "value": rate, "unit": "points/s",
         "baseline": f"{base:.0f} points/s (per-point lstsq loop)", "note": f"target >= 100000; n={n}"},
        {"benchmark": "calibrate: project into 4 cameras", "value": prate, "unit": "points/s",
         "baseline": "", "note": f"n={n}"},
        {"benchmark": "calibrate: noise-free fit max reprojection", "value": exact, "unit": "px",
         "baseline": "", "note": f"target < 0.01; {src}"},
        {"benchmark": "calibrate: 0.5 px noise, RMS residual", "value": float(np.mean(rms)), "unit": "px",
         "baseline": "", "note": f"expected 0.5*sqrt((2M-11)/2M); {trials} trials"},
        {"benchmark": "calibrate: 0.5 px noise, sigma estimate", "value": float(np.mean(sig)), "unit": "px",
         "baseline": "", "note": "sqrt(SSE/(2M-11)); should be ~0.5"},
        {"benchmark": "calibrate: 0.5 px noise, marker 3D RMS error", "value": float(np.mean(e3)), "unit": "mm",
         "baseline": "", "note": "markers reconstructed from all cameras vs object"},
        {"benchmark": "calibrate: LOO flags exactly the 5 px marker", "value": flagged_ok / trials, "unit": "fraction",
         "baseline": "", "note": f"{trials} trials, 0.5 px noise"},
    ]


if __name__ == "__main__":
    for row in run(quick=True):
        print(row)
