"""Tracker benchmarks: accuracy against the simulated rig's ground truth on scene families, and speed.

Scenes (labrig.sim.family): the tracker is measured on HELD-OUT families (fur,
belt, light, gain, noise, blur, camera pose, lens, speed and gait drawn per
seed from ranges no parameter was chosen on) and, separately, on the TUNING
families and the legacy scene; the held-out figures are the headline. Each
family's DLT is a simulated Lego calibration, not the exact camera matrices.

Accuracy (issue 7 "Measured", issue 12): a frame is wrong for a paw in a
camera when the tracked point is > 15 px from the true paw tip (or missing).
While tracking, a run of wrong frames reaching 25 frames is a major error: the
paw is corrected at truth in that camera through the corrections mechanism (as
a user at the review screen would) and tracking continues; "corrections per
1000 frames" counts these. The minor errors are counted on the run as stored
(after gap interpolation and smoothing): a run of wrong frames that ends by
itself within 25 frames. Errors are per 1000 four-camera frames (8 camera-paw
tracks), per family and per speed band of the belt (the band of the frame the
error starts in). Also median / p95 2D error (px) against the tip, 3D error
(mm), the mean 2D bias (dx, dy) per paw over its right frames where the camera
sees it (the tip's definition is judged where there is a tip to see; where the
paw is hidden, the point is the gap's fill, which the error counts and the
medians measure; the bias over all right frames is printed beside it; session
17 found a gallop's worst paw bias 0.98 px over all frames and 0.39 px where
seen, its hidden swing frames filled 3-6 px ahead), and the share of automatic starts
(labrig.track.autostart on the first frames, no click) that found all eight
points with none unsure.

Speed: four-camera frames per second in one process, excluding the time the
simulator spends rendering full frames (reported separately), and the
superpixel step alone (numba vs scikit-image) on a paw-sized crop.
"""
from __future__ import annotations

import time

import numpy as np

from labrig.track.evaluate import MAJOR_FRAMES, WRONG_PX, error_runs, is_wrong

METHODS = ("full", "slic3d", "slic2d")
PAPER = {"full": (2.54, 5.29), "slic3d": (11.43, 10.29), "slic2d": (13.23, 8.06)}
BANDS = ((0.0, 250.0, "10-25 cm/s"), (250.0, 450.0, "25-45 cm/s"), (450.0, 1e9, "45-70 cm/s"))


def _init_csv(rig, frame=0):
    from labrig.conventions import PAWS
    rows = ["camera,paw,frame,x,y"]
    for c in range(4):
        for p, paw in enumerate(PAWS):
            if paw.endswith(rig.sides[c]):
                x, y = rig.truth.uv[frame, c, p]
                rows.append(f"{c + 1},{paw},{frame},{x:.2f},{y:.2f}")
    return "\n".join(rows) + "\n"


def band_of(speed_mm_s: float) -> str:
    return next(name for lo, hi, name in BANDS if lo <= speed_mm_s < hi)


def accuracy(seed: int, n_frames: int, methods=METHODS, family: str | None = None, params: dict | None = None) -> dict:
    from labrig.sim.rig import SimRig
    from labrig.track.pipeline import TrackingSession
    from labrig.track.source import as_source
    rig = SimRig(seed=seed, n_frames=n_frames, family=family)
    truth = rig.truth
    src = as_source(rig)                      # one source: each frame rendered once for all methods
    own = [(c, p) for c in range(4) for p in range(4) if (p < 2) == (rig.sides[c] == "right")]
    W, H = rig.width, rig.height
    bands = [band_of(v) for v in truth.belt_speed]
    ses = {m: TrackingSession(src, _init_csv(rig), method=m, params=params) for m in methods}
    runlen = {m: dict.fromkeys(own, 0) for m in methods}
    major = {m: [] for m in methods}            # the band of each major error's first frame
    pending = {m: {} for m in methods}
    t_track = dict.fromkeys(methods, 0.0)
    t_cpu = dict.fromkeys(methods, 0.0)
    first = ses[methods[0]].next_frame
    for n in range(first, n_frames):
        for m in methods:
            t, tc = time.perf_counter(), time.process_time()
            ses[m].step(pending[m]); pending[m] = {}
            t_track[m] += time.perf_counter() - t
            t_cpu[m] += time.process_time() - tc
            xy = ses[m].run.xy[n]
            for c, p in own:
                tu, tv = truth.uv[n, c, p]
                if not (0 <= tu < W and 0 <= tv < H):
                    continue
                e = float(np.hypot(*(xy[c, p] - truth.uv[n, c, p])))
                if not e <= WRONG_PX:
                    runlen[m][c, p] += 1
                    if runlen[m][c, p] >= MAJOR_FRAMES:
                        major[m].append(bands[n - MAJOR_FRAMES + 1]); runlen[m][c, p] = 0
                        if n + 1 < n_frames:
                            pending[m][c, p] = tuple(map(float, truth.uv[n + 1, c, p]))
                elif runlen[m][c, p]:
                    runlen[m][c, p] = 0
    out = {"family": rig.family, "seed": seed, "bands": bands, "auto": auto_start(rig, src)}
    for m in methods:
        run = ses[m].finish()
        long_runs, minor = stored_errors(run, truth, own, W, H, first, bands)
        io = run.params["timing_s"]["frame_io"]
        cells = np.zeros(run.xy.shape[:3], bool)
        for c, p in own:
            cells[1:, c, p] = True
        d2 = (run.xy - truth.uv)
        e2 = np.linalg.norm(d2, axis=-1)
        e3 = np.linalg.norm(run.xyz[1:] - truth.xyz[1:], axis=-1)
        good = cells & (e2 <= WRONG_PX)
        seen = good & truth.visible           # the tip's own bias: where the camera sees the paw
        bias, bias_all = _paw_bias(d2, seen), _paw_bias(d2, good)
        bias_cam = {(c, p): (float(d2[:, c, p, 0][seen[:, c, p]].mean()), float(d2[:, c, p, 1][seen[:, c, p]].mean()))
                    for c, p in own if seen[:, c, p].any()}
        out[m] = dict(major=major[m] + long_runs, minor=minor, frames=n_frames, e2=e2[cells],
                      e2_band=[e2[f][cells[f]] for f in range(n_frames)], e3=e3.ravel(), bias=bias,
                      bias_all=bias_all, bias_cam=bias_cam, track_s=t_track[m], cpu_s=t_cpu[m], io_s=io, counts=run.status_counts())
    return out


def _paw_bias(d2: np.ndarray, cells: np.ndarray) -> dict:
    """Per paw, the mean (dx, dy) of the tracked point minus the true tip over ``cells`` (F, C, 4)."""
    return {p: (float(d2[:, :, p, 0][cells[:, :, p]].mean()), float(d2[:, :, p, 1][cells[:, :, p]].mean()))
            for p in range(4) if cells[:, :, p].any()}


def auto_start(rig, src) -> dict:
    """The automatic start on the trial's first frames: all eight points found (none unsure), and their error."""
    from labrig.track.autostart import find_paws
    try:
        found = find_paws(src)
    except Exception as exc:                   # a failure to start is a result here, not a crash
        return {"ok": False, "unsure": ["all"], "error_px": np.nan, "why": str(exc)}
    f = found.frame
    errs = [float(np.hypot(*(xy - rig.truth.uv[f, c, p]))) for (c, p), xy in found.points.items()]
    worst = max(errs) if errs else np.nan
    return {"ok": not found.unsure and worst <= WRONG_PX, "unsure": found.unsure, "error_px": worst, "why": ""}


def stored_errors(run, truth, own, W, H, first, bands=None) -> tuple[list, list]:
    """The bands (speed band of the first frame; None without ``bands``) of the wrong runs of >= 25 frames
    not ended by a correction, and of the wrong runs ending by themselves, in a stored run.

    Counted by labrig.track.evaluate.error_runs, the definition `labrig demo` uses too; a run
    still open at the end is not counted here (the tracking loop counted it if it reached 25 frames).
    """
    from labrig.store.tracks import STATUS
    long_runs, minor = [], []
    for c, p in own:
        tu, tv = truth.uv[first:, c, p, 0], truth.uv[first:, c, p, 1]
        scored = (tu >= 0) & (tu < W) & (tv >= 0) & (tv < H)
        wrong = is_wrong(np.hypot(*(run.xy[first:, c, p] - truth.uv[first:, c, p]).T))
        corrected = run.status[first:, c, p] == STATUS["corrected"]
        for start, kind in error_runs(wrong, scored, corrected, unfinished="ignore"):
            (minor if kind == "minor" else long_runs).append(bands[first + start] if bands else None)
    return long_runs, minor


def track_speed(n_frames: int, family: str = "black-green-walk", seed: int = 1, rounds: int = 3) -> dict:
    """Four-camera frames per second of method full in this process, on frames rendered beforehand
    (the simulator's rendering is not the tracker's time); wall clock and the process's CPU time; the
    baseline in the same run: the fixed colour constants (appearance='fixed') instead of the learned.

    This machine's cores are shared, and one timing of the same code varies by up to 1.6x (16.5 and
    26.8 frames/s within three minutes, session 15). So the two are timed in alternating rounds on the
    same rendered frames, and the best round of each is reported (noise only ever slows a round), with
    the median beside it."""
    frames, init = _rendered(n_frames, family, seed)
    learned, fixed = [], []
    for _ in range(rounds):
        learned.append(_speed(frames, init, None))
        fixed.append(_speed(frames, init, {"appearance": "fixed"}))
    best, best_fixed = max(learned), max(fixed)
    med, med_fixed = float(np.median([r[0] for r in learned])), float(np.median([r[0] for r in fixed]))
    return dict(benchmark="track full: speed", value=best[0], unit="4-camera frames/s",
                baseline=f"fixed colours {best_fixed[0]:.1f}; target 25",
                note=f"1 process, {best[2]} frames of {family} rendered beforehand, best of {rounds} "
                     f"alternating rounds (median {med:.1f}, fixed colours {med_fixed:.1f}); by the "
                     f"process's CPU time {best[1]:.1f} (fixed colours {best_fixed[1]:.1f}); {_load()}")


def _rendered(n_frames: int, family: str, seed: int):
    """A trial's frames rendered beforehand, its source and the init points at truth."""
    from labrig.sim.rig import SimRig
    from labrig.track.source import as_source
    rig = SimRig(seed=seed, n_frames=n_frames, family=family)
    frames = {(c, f): rig.render_rgb(c, f) for c in range(4) for f in range(n_frames)}
    src = as_source(rig)
    src.crop = lambda c, n, x0, y0, x1, y1: frames[c, n][y0:y1, x0:x1]
    return (src, n_frames), _init_csv(rig)


def _speed(rendered, init, params: dict | None) -> tuple[float, float, int]:
    from labrig.track.pipeline import TrackingSession
    src, n_frames = rendered
    ses = TrackingSession(src, init, params=params)
    for _ in range(10):                              # warm-up (numba, caches)
        ses.step()
    t, tc = time.perf_counter(), time.process_time()
    n0 = ses.next_frame
    while ses.next_frame < n_frames:
        ses.step()
    wall, cpu = time.perf_counter() - t, time.process_time() - tc
    n = ses.next_frame - n0
    return n / wall, n / cpu, n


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


def _held_out_seeds() -> tuple[int, ...]:
    """The held-out seeds: 101, 102 (reported since session 8), or LABRIG_HELD_OUT_SEEDS="103,104"
    for seeds never run before (a check that the held-out families were not tuned on by repetition)."""
    import os
    env = os.environ.get("LABRIG_HELD_OUT_SEEDS", "").strip()
    if not env:
        return (101, 102)
    seeds = tuple(int(s) for s in env.split(",") if s.strip())
    if not seeds or any(s < 100 for s in seeds):
        raise ValueError(f"LABRIG_HELD_OUT_SEEDS={env!r}: give held-out seeds >= 100, comma-separated")
    return seeds


HELD_OUT_SEEDS = _held_out_seeds()
TUNING_SEEDS = (1,)


def _family_rows(results: list[dict], role: str) -> tuple[list[dict], dict]:
    """Rows per family and speed band (method full), and the worst family's figures."""
    from labrig.conventions import PAWS
    rows, worst = [], None
    fams = sorted({r["family"] for r in results})
    for fam in fams:
        rs = [r for r in results if r["family"] == fam]
        frames = sum(r["full"]["frames"] for r in rs)
        per = 1000.0 / frames
        e2 = np.concatenate([r["full"]["e2"] for r in rs]); e2 = np.where(np.isfinite(e2), e2, 1e6)
        e3 = np.concatenate([r["full"]["e3"] for r in rs]); e3 = e3[np.isfinite(e3)]
        maj = sum(len(r["full"]["major"]) for r in rs) * per
        mino = sum(len(r["full"]["minor"]) for r in rs) * per
        auto = np.mean([r["auto"]["ok"] for r in rs])
        seeds = ",".join(str(r["seed"]) for r in rs)
        note = f"{role}; seeds {seeds} x {rs[0]['full']['frames']} frames"
        fig = dict(family=fam, major=maj, minor=mino, median=float(np.median(e2)))
        if worst is None or (maj, mino, fig["median"]) > (worst["major"], worst["minor"], worst["median"]):
            worst = fig
        rows += [
            dict(benchmark=f"track {fam}: corrections", value=maj, unit="per 1000 frames", baseline="paper 2.54",
                 note=note + "; a major error corrected at truth"),
            dict(benchmark=f"track {fam}: minor errors", value=mino, unit="per 1000 frames", baseline="paper 5.29",
                 note=note),
            dict(benchmark=f"track {fam}: 2D error median", value=float(np.median(e2)), unit="px",
                 baseline="target 1.5", note=f"p95 {np.percentile(e2, 95):.1f} px; against the paw tip"),
            dict(benchmark=f"track {fam}: 3D error median", value=float(np.median(e3)) if e3.size else np.nan,
                 unit="mm", baseline="", note=f"p95 {np.percentile(e3, 95):.1f} mm" if e3.size else ""),
            dict(benchmark=f"track {fam}: automatic start, no click", value=100.0 * auto, unit="% of trials",
                 baseline="moonshot 90", note="; ".join(f"seed {r['seed']}: " + (
                     "all 8 found" if r["auto"]["ok"] else f"unsure {', '.join(r['auto']['unsure']) or 'none'}, "
                     f"worst {r['auto']['error_px']:.1f} px") for r in rs)),
        ]
        bias = []
        for p in range(4):
            b = [r["full"]["bias"][p] for r in rs if p in r["full"]["bias"]]
            if b:
                bias.append(f"{PAWS[p]} {np.mean([x for x, _ in b]):+.2f},{np.mean([y for _, y in b]):+.2f}")
        worst_cam = max(((max(abs(x), abs(y)), c, p) for r in rs for (c, p), (x, y) in r["full"]["bias_cam"].items()),
                        default=(np.nan, 0, 0))
        worst_all = max((max(abs(x), abs(y)) for r in rs for x, y in r["full"]["bias_all"].values()), default=np.nan)
        rows.append(dict(benchmark=f"track {fam}: 2D bias dx,dy per paw, where seen", value=float(max(
            max(abs(x), abs(y)) for r in rs for x, y in r["full"]["bias"].values())), unit="px (worst |mean|)",
            baseline="target < 1", note="; ".join(bias) + f"; worst camera-paw {worst_cam[0]:.2f} px "
                                                          f"(cam{worst_cam[1] + 1} {PAWS[worst_cam[2]]}); over all "
                                                          f"right frames, hidden ones filled too: {worst_all:.2f} px"))
        for _, _, band in BANDS:
            n_band = sum(r["bands"].count(band) for r in rs)
            if not n_band:
                continue
            mj = sum(r["full"]["major"].count(band) for r in rs)
            mn = sum(r["full"]["minor"].count(band) for r in rs)
            eb = np.concatenate([np.concatenate([r["full"]["e2_band"][f] for f in range(len(r["bands"]))
                                                 if r["bands"][f] == band] or [np.zeros(0)]) for r in rs])
            eb = np.where(np.isfinite(eb), eb, 1e6)
            if not eb.size:         # the band's only frame is the first (not scored)
                continue
            rows.append(dict(benchmark=f"track {fam} {band}: corrections / minor", value=1000.0 * mj / n_band,
                             unit="per 1000 frames", baseline="paper 2.54 / 5.29",
                             note=f"minor {1000.0 * mn / n_band:.2f}; 2D median {np.median(eb):.2f} / p95 "
                                  f"{np.percentile(eb, 95):.1f} px; {n_band} frames"))
    return rows, worst


HELD_OUT_FRAMES = 400          # two seeds per family (~25 min on a loaded 2-core machine)
TUNING_FRAMES = 200


def _accuracy_job(job: tuple) -> dict:
    seed, n_frames, methods, fam = job
    return accuracy(seed, n_frames, methods, family=fam)


def _run_jobs(jobs: list[tuple]) -> list[dict]:
    """The trials in up to 2 forked worker processes (each trial tracks in one process; the speed
    figure is per process). Jobs are shared out by their size (frames x methods)."""
    import multiprocessing as mp
    import os
    workers = max(1, min(2, os.cpu_count() or 1, len(jobs)))
    if workers == 1:
        return [_accuracy_job(j) for j in jobs]
    share: list[list[int]] = [[] for _ in range(workers)]
    load = [0] * workers
    for i in sorted(range(len(jobs)), key=lambda i: -jobs[i][1] * len(jobs[i][2])):
        w = load.index(min(load)); share[w].append(i); load[w] += jobs[i][1] * len(jobs[i][2])
    ctx = mp.get_context("fork")               # forked: the workers need not import this file by name
    q = ctx.Queue()

    def work(idx: list[int]) -> None:
        for i in idx:
            try:
                q.put((i, _accuracy_job(jobs[i])))
            except Exception as exc:           # reported by the parent, not a silent hang
                q.put((i, RuntimeError(f"trial {jobs[i]}: {exc!r}")))

    procs = [ctx.Process(target=work, args=(idx,)) for idx in share]
    for p in procs:
        p.start()
    out: dict[int, dict] = {}
    import queue
    while len(out) < len(jobs):
        try:
            i, res = q.get(timeout=60)
        except queue.Empty:
            if not any(p.is_alive() for p in procs):
                raise RuntimeError("a benchmark worker died") from None
            continue
        if isinstance(res, Exception):
            raise res
        out[i] = res
    for p in procs:
        p.join()
    return [out[i] for i in range(len(jobs))]


def run(quick: bool) -> list[dict]:
    from labrig.sim.family import HELD_OUT, TUNING
    n_held = 150 if quick else HELD_OUT_FRAMES
    n_tune = TUNING_FRAMES
    jobs = [(s, n_held, ("full",), f) for f in HELD_OUT for s in (HELD_OUT_SEEDS[:1] if quick else HELD_OUT_SEEDS)]
    n_h = len(jobs)
    if not quick:
        jobs += [(s, n_tune, ("full",), f) for f in TUNING for s in TUNING_SEEDS]
        jobs.append((0, n_tune, METHODS, None))    # the methods side by side on the legacy scene
    results = _run_jobs(jobs)
    held, tuned = results[:n_h], results[n_h:n_h + (len(TUNING) * len(TUNING_SEEDS) if not quick else 0)]
    legacy = results[n_h + len(tuned):]
    rows, worst = _family_rows(held, "held-out")
    rows.insert(0, dict(benchmark="track held-out: worst family", value=worst["major"], unit="corrections/1000",
                        baseline="paper 2.54 / 5.29 / 1.5 px",
                        note=f"{worst['family']}: minor {worst['minor']:.2f}/1000, 2D median {worst['median']:.2f} px;"
                             f" held-out families {', '.join(HELD_OUT)}; tuning {', '.join(TUNING)}"))
    if tuned:
        rows += _family_rows(tuned, "TUNING family (not held out)")[0]
    if legacy:         # the methods side by side on the legacy scene (the simulator before families; tuned on)
        rows += _method_rows(legacy, n_tune)
    rows.append(track_speed(40 if quick else 120))
    sp = superpixel_speed(10 if quick else 30)
    rows.append(dict(benchmark="superpixels numba SLIC 141x81", value=sp["numba"], unit="ms",
                     baseline=f"skimage {sp['skimage']:.2f} ms", note="~147 segments, paw crop from the sim"))
    return rows


def _load() -> str:
    import os
    try:
        return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg()) + f" on {os.cpu_count()} CPUs"
    except OSError:
        return "unknown"


def _method_rows(results: list[dict], n_frames: int) -> list[dict]:
    rows = []
    total_frames = sum(r["full"]["frames"] for r in results)
    per = 1000.0 / total_frames
    for m in METHODS:
        maj = sum(len(r[m]["major"]) for r in results) * per
        mino = sum(len(r[m]["minor"]) for r in results) * per
        e2 = np.concatenate([r[m]["e2"] for r in results]); e2 = np.where(np.isfinite(e2), e2, 1e6)
        e3 = np.concatenate([r[m]["e3"] for r in results]); e3 = e3[np.isfinite(e3)]
        note = f"legacy scene (TUNED ON), {len(results)} seed(s) x {n_frames} frames"
        track_s = sum(r[m]["track_s"] for r in results)
        io_s = sum(r[m]["io_s"] for r in results)
        fps = (total_frames - len(results)) / max(1e-9, track_s - io_s)
        rows += [
            dict(benchmark=f"track {m} legacy: major / minor", value=maj, unit="per 1000 frames",
                 baseline=f"paper {PAPER[m][0]} / {PAPER[m][1]}", note=f"minor {mino:.2f}; {note}"),
            dict(benchmark=f"track {m} legacy: 2D median", value=float(np.median(e2)), unit="px", baseline="",
                 note=f"p95 {np.percentile(e2, 95):.1f} px; 3D median {np.median(e3):.2f} mm; {fps:.1f} frames/s"),
        ]
    return rows


if __name__ == "__main__":
    import sys
    for r in run("--full" not in sys.argv):
        print(f"{r['benchmark']:<40} {r['value']:>10.2f} {r['unit']:<18} {r['baseline']:<22} {r['note']}")
