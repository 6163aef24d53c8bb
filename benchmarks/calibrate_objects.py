"""Calibration on objects it was not tuned on: marker finding, reprojection, paw-volume error.

Held-out scenes only (labrig.sim.lego_scenes.random_scene seeds >= HELD_OUT_FROM; the
finder's thresholds were set on seeds below it: 1-49, 1284, 1735, also resized). Scenes
2000-2002 by default; LABRIG_HELD_OUT_SCENES="2006-2011" (or "2000,2003") others. Per camera:
6 seeds clicked at random visible markers with 1.5 px error, then labrig.calibrate.rig.find_markers.

* found: markers used / markers wholly visible (target >= 95%); wrong = used but > 1.5 px off.
* true RMS: the fitted camera's reprojection of the true marker positions against
  their true pixels; baseline: a fit on the true pixels of every wholly visible marker
  plus Gaussian noise of the finder's own centre error (per axis), same model.
* paw volume: RMS / max px between the fitted and the exact camera over a grid of the
  paw volume (x over the object, y +-30 mm, z 0-40 mm).
* with lens distortion on (the simulator's k1): the same with the distortion model
  offered (chosen by leave-one-out) and with the plain DLT only.
* small / large balls: the same held-out scenes with the ball diameter forced to look
  6-8 px and 40-50 px across (plain DLT).
"""
from __future__ import annotations

import dataclasses
import os
from collections import Counter

import numpy as np

from labrig.calibrate.distortion import choose_model, project_distorted
from labrig.geometry.dlt import project
from labrig.geometry.fit import fit_dlt
from labrig.calibrate.rig import find_markers
from labrig.sim.lego_scenes import HELD_OUT_FROM, random_scene

GRID = np.stack(np.meshgrid(np.linspace(-90, 90, 10), np.linspace(-30, 30, 5), np.linspace(0, 40, 5)),
                -1).reshape(-1, 3)


def _names(ids: list[int]) -> str:
    return f"{ids[0]}..{ids[-1]}" if ids == list(range(ids[0], ids[-1] + 1)) else ",".join(map(str, ids))


def _rms(a, b):
    d = np.sum((a - b) ** 2, axis=-1)
    return float(np.sqrt(np.nanmean(d))), float(np.sqrt(np.nanmax(d)))


def _camera_figures(scene, c, rng, distortion_model: bool):
    img, t, cam, obj = scene.render(c), scene.truth(c), scene.cameras()[c], scene.object_points
    full = t["full"]
    seeds = np.full((25, 2), np.nan)
    ids = rng.choice(np.flatnonzero(full), 6, replace=False)
    seeds[ids] = t["uv"][ids] + rng.normal(0, 1.5, (6, 2))
    uv, status = find_markers(img, obj, seeds)
    used = np.all(np.isfinite(uv), axis=1)
    err = np.linalg.norm(uv - t["uv"], axis=1)
    good = used & (err <= 1.5)
    sd = np.nanstd(uv[good] - t["uv"][good], axis=0) if good.sum() > 2 else np.array([0.3, 0.3])
    bias = np.abs(np.nanmean(uv[good] - t["uv"][good], axis=0)) if good.any() else np.zeros(2)
    noise = np.sqrt(sd ** 2 + bias ** 2)
    L, d, _ = choose_model(obj, uv, allow=distortion_model)
    true_rms = _rms(project_distorted(L, d, obj[full]), t["uv"][full])[0]
    base = t["uv"].copy()
    base[~full] = np.nan
    base += rng.normal(0, 1, base.shape) * noise
    Lb, db, _ = choose_model(obj, base, allow=distortion_model)
    base_rms = _rms(project_distorted(Lb, db, obj[full]), t["uv"][full])[0]
    paw = _rms(project_distorted(L, d, GRID), cam.project(GRID))
    return {"share": used[full].sum() / full.sum(), "wrong": int((used & ~(err <= 1.5)).sum()),
            "centre_px": float(np.sqrt(np.mean(noise ** 2))), "true_rms": true_rms, "base_rms": base_rms,
            "paw_rms": paw[0], "paw_max": paw[1], "chosen": d is not None,
            "unfound": [status[m] for m in np.flatnonzero(full & ~used)]}


def _rows(name: str, src: str, figs: list[dict]) -> list[dict]:
    share = np.array([f["share"] for f in figs])
    why = Counter(s for f in figs for s in f["unfound"])
    why_txt = ", ".join(f"{k} {v}" for k, v in why.most_common()) or "none"
    ratio = np.array([f["true_rms"] / f["base_rms"] for f in figs])
    per_cam = " ".join(f"{v:.2f}" for v in share)
    return [
        {"benchmark": f"{name}: visible markers found", "value": float(share.mean()), "unit": "fraction",
         "baseline": f"min camera {share.min():.2f}", "note": f"target >= 0.95; wrong {sum(f['wrong'] for f in figs)}; "
                                                               f"per camera {per_cam}; unfound whole balls: {why_txt}; {src}"},
        {"benchmark": f"{name}: centre error", "value": float(np.median([f['centre_px'] for f in figs])),
         "unit": "px", "baseline": "", "note": "median over cameras of the per-axis RMS vs truth"},
        {"benchmark": f"{name}: true markers reprojection RMS", "value": float(np.median([f['true_rms'] for f in figs])),
         "unit": "px", "baseline": f"{np.median([f['base_rms'] for f in figs]):.3f} px fit on true+same noise",
         "note": f"ratio median {np.median(ratio):.2f}, max {ratio.max():.2f} (target <= 1.2)"},
        {"benchmark": f"{name}: paw volume vs exact camera", "value": float(np.median([f['paw_rms'] for f in figs])),
         "unit": "px RMS", "baseline": "", "note": f"max camera RMS {max(f['paw_rms'] for f in figs):.3f}, worst point "
                                                  f"{max(f['paw_max'] for f in figs):.2f} px; distortion chosen in "
                                                  f"{sum(f['chosen'] for f in figs)}/{len(figs)} cameras"},
    ]


def sized(scene, diameter_px: float, max_mm: float = 9.0):
    """The held-out scene with its balls resized to look about diameter_px across (the
    generator's own range is 1.4-9 mm; 9 mm balls still clear their neighbours)."""
    px_per_mm = float(np.median(scene.truth(0)["diameter_px"])) / scene.ball_diameter
    return dataclasses.replace(scene, ball_diameter=min(max_mm, diameter_px / px_per_mm))


def scenes(quick: bool) -> list[int]:
    """The held-out scenes: HELD_OUT_FROM.. +2 (1 with quick), or LABRIG_HELD_OUT_SCENES="2006-2011" or
    "2000,2003" (scenes >= HELD_OUT_FROM only)."""
    env = os.environ.get("LABRIG_HELD_OUT_SCENES", "").strip()
    if not env:
        return list(range(HELD_OUT_FROM, HELD_OUT_FROM + (1 if quick else 3)))
    out: list[int] = []
    for part in env.split(","):
        a, _, b = part.partition("-")
        try:
            out += list(range(int(a), int(b or a) + 1))
        except ValueError:
            raise ValueError(f"LABRIG_HELD_OUT_SCENES={env!r}: {part!r} is not a scene or a range A-B") from None
    if not out or min(out) < HELD_OUT_FROM:
        raise ValueError(f"LABRIG_HELD_OUT_SCENES={env!r}: give held-out scenes >= {HELD_OUT_FROM}")
    return out


def run(quick: bool) -> list[dict]:
    ids = scenes(quick)
    n = len(ids)
    rows = []
    for label, dist, models in (("distortion off", False, (True,)),
                                ("distortion on", True, (True, False))):
        for model in models:
            figs = []
            n_sc = n if not dist else max(1, n // 2 + 1)
            for k in range(n_sc):
                sc = random_scene(ids[k], distortion=dist)
                rng = np.random.default_rng(ids[k] - HELD_OUT_FROM)
                for c in range(4):
                    figs.append(_camera_figures(sc, c, rng, model))
            name = f"calibrate objects ({label}, {'model offered' if model else 'plain DLT'})"
            rows += _rows(name, figs=figs, src=f"held-out scenes {_names(ids[:n_sc])}, 4 cams")
    # the same held-out scenes with the balls forced small (6-8 px) and large (~45 px): the
    # finder's claimed range; plain DLT (distortion off), 6 seeds as above
    for label, size_px in (("small balls ~7 px", lambda k: 6.0 + k), ("large balls ~45 px", lambda k: 40.0 + 5 * k)):
        figs = []
        for k in range(n):
            sc = sized(random_scene(ids[k]), size_px(k % 3))
            rng = np.random.default_rng(ids[k] - HELD_OUT_FROM)
            for c in range(4):
                figs.append(_camera_figures(sc, c, rng, False))
        sizes = ", ".join(f"{np.median(sized(random_scene(ids[k]), size_px(k % 3)).truth(0)['diameter_px']):.1f}"
                          for k in range(n))
        rows += _rows(f"calibrate objects ({label}, plain DLT)", figs=figs,
                      src=f"held-out scenes {_names(ids)} resized to {sizes} px, 4 cams")
    return rows


if __name__ == "__main__":
    import sys
    for row in run(quick="--quick" in sys.argv):
        print(row)
