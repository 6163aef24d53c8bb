"""Tracker benchmarks: accuracy against the simulated rig's ground truth, and speed.

Accuracy (issue 7 "Measured"): per seed, the three methods track the same
simulated trial in lockstep (each frame rendered once). A frame is wrong for
a paw in a camera when the tracked point is > 15 px from the truth (or
missing). While tracking, a run of wrong frames reaching 25 frames is a major
error: the paw is corrected at truth in that camera through the corrections
mechanism (as a user at the review screen would) and tracking continues.
The minor errors are counted on the run as stored, after tracking: a run of
wrong frames that ends by itself within 25 frames (the tracker revises the
past only by interpolating short gaps between two detections; a wrong run
the correction ended is not counted again, and a stored wrong run of 25 or
more frames the correction did not end counts as major). Errors are per 1000
four-camera frames (8 camera-paw tracks). Also median / p95 2D error (px) and
3D error (mm).

Speed: four-camera frames per second in one process, excluding the time the
simulator spends rendering full frames (reported separately), and the
superpixel step alone (numba vs scikit-image) on a paw-sized crop.
"""
from __future__ import annotations

import time

import numpy as np

WRONG_PX = 15.0
MAJOR_FRAMES = 25
METHODS = ("full", "slic3d", "slic2d")
PAPER = {"full": (2.54, 5.29), "slic3d": (11.43, 10.29), "slic2d": (13.23, 8.06)}


def _init_csv(rig, frame=0):
    from labrig.conventions import PAWS
    rows = ["camera,paw,frame,x,y"]
    for c in range(4):
        for p, paw in enumerate(PAWS):
            if paw.endswith(rig.sides[c]):
                x, y = rig.truth.uv[frame, c, p]
                rows.append(f"{c + 1},{paw},{frame},{x:.2f},{y:.2f}")
    return "\n".join(rows) + "\n"


def accuracy(seed: int, n_frames: int, methods=METHODS) -> dict:
    from labrig.sim.rig import SimRig
    from labrig.track.pipeline import TrackingSession
    from labrig.track.source import as_source
    rig = SimRig(seed=seed, n_frames=n_frames)
    truth = rig.truth
    src = as_source(rig)                      # one source: each frame rendered once for all methods
    own = [(c, p) for c in range(4) for p in range(4) if (p < 2) == (rig.sides[c] == "right")]
    W, H = rig.width, rig.height
    ses = {m: TrackingSession(src, _init_csv(rig), method=m) for m in methods}
    runlen = {m: dict.fromkeys(own, 0) for m in methods}
    major = dict.fromkeys(methods, 0)
    pending = {m: {} for m in methods}
    t_track = dict.fromkeys(methods, 0.0)
    first = ses[methods[0]].next_frame
    for n in range(first, n_frames):
        for m in methods:
            t = time.perf_counter()
            ses[m].step(pending[m]); pending[m] = {}
            t_track[m] += time.perf_counter() - t
            xy = ses[m].run.xy[n]
            for c, p in own:
                tu, tv = truth.uv[n, c, p]
                if not (0 <= tu < W and 0 <= tv < H):
                    continue
                e = float(np.hypot(*(xy[c, p] - truth.uv[n, c, p])))
                if not e <= WRONG_PX:
                    runlen[m][c, p] += 1
                    if runlen[m][c, p] >= MAJOR_FRAMES:
                        major[m] += 1; runlen[m][c, p] = 0
                        if n + 1 < n_frames:
                            pending[m][c, p] = tuple(map(float, truth.uv[n + 1, c, p]))
                elif runlen[m][c, p]:
                    runlen[m][c, p] = 0
    out = {}
    for m in methods:
        run = ses[m].finish()
        long_runs, minor = stored_errors(run, truth, own, W, H, first)
        major[m] += long_runs
        io = run.params["timing_s"]["frame_io"]
        cells = np.zeros(run.xy.shape[:3], bool)
        for c, p in own:
            cells[1:, c, p] = True
        e2 = np.linalg.norm(run.xy - truth.uv, axis=-1)[cells]
        e3 = np.linalg.norm(run.xyz[1:] - truth.xyz[1:], axis=-1).ravel()
        out[m] = dict(major=major[m], minor=minor, frames=n_frames, e2=e2, e3=e3,
                      track_s=t_track[m], io_s=io, counts=run.status_counts())
    return out


def stored_errors(run, truth, own, W, H, first) -> tuple[int, int]:
    """(wrong runs of >= 25 frames not ended by a correction, wrong runs ending by themselves) in a stored run."""
    from labrig.store.tracks import STATUS
    long_runs = minor = 0
    for c, p in own:
        k = 0
        for n in range(first, run.xy.shape[0]):
            tu, tv = truth.uv[n, c, p]
            if not (0 <= tu < W and 0 <= tv < H):
                continue
            if not float(np.hypot(*(run.xy[n, c, p] - truth.uv[n, c, p]))) <= WRONG_PX:
                k += 1
                continue
            if k and run.status[n, c, p] != STATUS["corrected"]:     # ended by itself
                if k < MAJOR_FRAMES:
                    minor += 1
                else:
                    long_runs += 1
            k = 0                 # a run still open at the end: counted while tracking if it reached 25
    return long_runs, minor


def superpixel_speed(reps: int = 30) -> dict:
    from labrig.sim.rig import SimRig
    from labrig.track.superpixels import NumbaSlic, SkimageSlic
    rig = SimRig(seed=0, n_frames=2)
    u, v = rig.truth.uv[0, 0, 0]
    img = rig.render_rgb(0, 0)
    crop = np.ascontiguousarray(img[int(v) - 40:int(v) + 41, int(u) - 70:int(u) + 71])
    res = {}
    for impl in (NumbaSlic(), SkimageSlic()):
        impl.segment(crop, 147)
        t = time.perf_counter()
        for _ in range(reps):
            impl.segment(crop, 147)
        res[impl.name] = (time.perf_counter() - t) / reps * 1e3
    return res


def run(quick: bool) -> list[dict]:
    seeds = (0,) if quick else (0, 1, 2)
    n_frames = 150 if quick else 1000
    results = [accuracy(s, n_frames) for s in seeds]
    rows = []
    total_frames = sum(r["full"]["frames"] for r in results)
    per = 1000.0 / total_frames
    for m in METHODS:
        maj = sum(r[m]["major"] for r in results) * per
        mino = sum(r[m]["minor"] for r in results) * per
        e2 = np.concatenate([r[m]["e2"] for r in results]); e2 = np.where(np.isfinite(e2), e2, 1e6)
        e3 = np.concatenate([r[m]["e3"] for r in results]); e3 = e3[np.isfinite(e3)]
        note = f"{len(seeds)} seed(s) x {n_frames} frames x 4 cameras, sim rig"
        rows += [
            dict(benchmark=f"track {m}: major errors", value=maj, unit="per 1000 frames",
                 baseline=f"paper {PAPER[m][0]}", note=note + "; corrected at truth after 25 wrong frames"),
            dict(benchmark=f"track {m}: minor errors", value=mino, unit="per 1000 frames",
                 baseline=f"paper {PAPER[m][1]}", note=note),
            dict(benchmark=f"track {m}: 2D error median", value=float(np.median(e2)), unit="px", baseline="",
                 note="own-side paws, all frames after init"),
            dict(benchmark=f"track {m}: 2D error p95", value=float(np.percentile(e2, 95)), unit="px",
                 baseline="", note="lost frames count as huge"),
            dict(benchmark=f"track {m}: 3D error median", value=float(np.median(e3)) if e3.size else np.nan,
                 unit="mm", baseline="", note=f"p95 {np.percentile(e3, 95):.1f} mm" if e3.size else ""),
        ]
        track_s = sum(r[m]["track_s"] for r in results)
        io_s = sum(r[m]["io_s"] for r in results)
        fps = (total_frames - len(seeds)) / max(1e-9, track_s - io_s)
        rows.append(dict(benchmark=f"track {m}: speed", value=fps, unit="4-camera frames/s",
                         baseline="target 25; paper 1.06", note=f"1 process, excluding sim rendering "
                         f"({io_s / max(1, total_frames - len(seeds)) * 1e3:.0f} ms/frame, paid once for all methods)"))
    sp = superpixel_speed(10 if quick else 30)
    rows.append(dict(benchmark="superpixels numba SLIC 141x81", value=sp["numba"], unit="ms",
                     baseline=f"skimage {sp['skimage']:.2f} ms", note="~147 segments, paw crop from the sim"))
    return rows


if __name__ == "__main__":
    import sys
    for r in run("--full" not in sys.argv):
        print(f"{r['benchmark']:<40} {r['value']:>10.2f} {r['unit']:<18} {r['baseline']:<22} {r['note']}")
