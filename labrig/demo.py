"""``labrig demo``: the whole job on the simulated rig, end to end, with a summary.

simulate -> record (emulated triggerbox + four sim cameras, through the real
recorder into a real trial file) -> calibrate (marker detection on rendered Lego
images, seeded with six markers per camera as a user would click them) ->
attach the calibration -> track the paws (initialised from the first frame as a
user would click them) -> store the run in the trial file -> export -> score
against the simulator's ground truth.

The "clicks" are the simulator's true positions plus a pixel or two of noise;
nothing else of the ground truth reaches the pipeline.
"""
from __future__ import annotations

import datetime as _dt
import threading
import time
from pathlib import Path

import numpy as np

from labrig.conventions import PAWS, default_camera_sides, paw_side
from labrig.progress import PhasedProgress, Progress

N_SEED_MARKERS = 6
DEMO_FAMILY = "agouti-grey-walk"


def _say(msg: str) -> None:
    print(msg, flush=True)


def _bar(label: str) -> Progress:
    """The demo's progress display (labrig.progress: a bar on a terminal, plain lines in logs)."""
    return Progress(f"  {label}")


def seed_clicks(marker_uv: np.ndarray, visible: np.ndarray, rng, n: int = N_SEED_MARKERS,
                noise_px: float = 1.0) -> np.ndarray:
    """(C, M, 2) marked positions: n visible markers per camera, spread over the ids, with click noise."""
    seeds = np.full(marker_uv.shape, np.nan)
    for c in range(marker_uv.shape[0]):
        ids = np.flatnonzero(visible[c])
        pick = ids[np.linspace(0, len(ids) - 1, min(n, len(ids))).round().astype(int)]
        seeds[c, pick] = marker_uv[c, pick] + rng.normal(0, noise_px, (len(pick), 2))
    return seeds


def init_rows(true_uv: np.ndarray, camera_names, sides, rng, noise_px: float = 1.0, frame: int = 0):
    """CSV rows camera,paw,frame,x,y for each camera's own-side paws at *frame*."""
    rows = ["camera,paw,frame,x,y"]
    for c, (name, side) in enumerate(zip(camera_names, sides)):
        for p, paw in enumerate(PAWS):
            if paw_side(paw) != side:
                continue
            x, y = true_uv[frame, c, p] + rng.normal(0, noise_px, 2)
            rows.append(f"{name},{paw},{frame},{x:.2f},{y:.2f}")
    return "\n".join(rows) + "\n"


def run_demo(out: Path, frames: int = 250, seed: int = 1, width: int = 2048, height: int = 700) -> int:
    from labrig.acquire.rig import open_rig
    from labrig.calibrate.report import save_caldir
    from labrig.calibrate.rig import calibrate_images
    from labrig.config import default_config
    from labrig.errors import ConfigError
    from labrig.track.evaluate import accuracy
    from labrig.sim.rig import SimRig
    from labrig.store.trial import TrialMeta, attach_calibration, open_trial

    if frames < 10:
        raise ConfigError(f"--frames must be at least 10, got {frames}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    t_start = time.perf_counter()

    # 1. simulate
    # a scene family the tracker was not tuned on (labrig.sim.family.HELD_OUT)
    sim = SimRig(seed=seed, n_frames=frames, width=width, height=height, family=DEMO_FAMILY)
    _say(f"[1/5] simulated rig: seed {seed}, {frames} frames at 250 Hz, 4 cameras {width}x{height}; "
         f"held-out scene {sim.scene.describe()}")
    counts = sim.truth.event_counts()
    _say("      scene events: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))

    # 2. record through the real recorder
    cfg = default_config().model_copy(update={"data_dir": out / "data"})
    cams = [c.model_copy(update={"roi": c.roi.model_copy(update={"width": width, "height": height})})
            for c in cfg.cameras]
    cfg = cfg.model_copy(update={"cameras": cams})
    session = _dt.date.today().isoformat()
    stamp = _dt.datetime.now().strftime("%H%M%S")
    meta = TrialMeta(subject="mouse01", session=session, trial=f"demo{stamp}", rig=cfg.rig_name,
                     operator="demo", note=f"labrig demo, sim seed {seed}")
    _say(f"[2/5] recording {frames} frames: emulated triggerbox (exactly {frames} pulses) -> 4 sim cameras")
    rec_progress = PhasedProgress(prefix="  ")

    with open_rig(cfg, sim_source=sim, prerender=frames) as rig:
        summary = rig.recorder().record(meta, frames, progress=rec_progress, cancel=threading.Event())
    rec_progress.close()
    for line in summary.format().splitlines():
        _say("      " + line)
    trial = Path(summary.path)
    if not summary.complete:
        _say(f"      trial incomplete: {summary.reason}")
        return 1

    # 3. calibrate from the Lego object images
    _say(f"[3/5] calibrating: Lego object, {N_SEED_MARKERS} markers marked per camera, the rest detected")
    images = {name: sim.render_calibration(c) for c, name in enumerate(sim.camera_names)}
    seeds = seed_clicks(sim.marker_uv, sim.marker_visible, rng)
    cal, fits, prepared = calibrate_images(images, sim.lego_points, seeds, bayer=sim.bayer,
                                           source="labrig demo (simulated Lego object)")
    caldir = save_caldir(out / "calibration", cal, fits, prepared)
    for f in fits:
        found = f.n_markers
        visible = int(sim.marker_visible[cal.index(f.name)].sum())
        flagged = f", flagged markers {f.flagged}" if f.flagged else ""
        _say(f"      {f.name}: {found}/{visible} visible markers found, RMS residual {f.rms:.3f} px{flagged}")
    true_err = _dlt_error_px(cal.coefs, sim)
    _say(f"      reprojection vs the true cameras over the tracked volume: median {true_err:.3f} px")
    attach_calibration(trial, cal)
    _say(f"      calibration saved in {caldir} and attached to the trial")

    # 4. track
    _say("[4/5] tracking the four paws (method full: SLIC + fusion + 3D Kalman + splines)")
    truth = sim.truth
    init_csv = trial.with_name(f"{trial.stem}.init.csv")      # where the lab worker looks for it
    init_csv.write_text(init_rows(truth.uv, sim.camera_names, sim.sides, rng))
    name, run, dt, state = _handoff(trial, cfg.data_dir, _bar("tracking"))
    _say(f"      handed over by the recorder's note to the lab worker (labrig worker, here in-process): "
         f"{frames} four-camera frames in {dt:.1f} s ({frames / dt:.1f} frames/s); stored as "
         f"tracking/{name} in the trial file; labrig ls: {state}")
    with open_trial(trial) as r:
        assert r.tracking_runs()  # noqa: S101 - written just above
    acc = accuracy(run.xy, run.xyz, truth.uv, truth.xyz, sim.sides, image_size=(sim.width, sim.height))
    _say("      accuracy vs ground truth, with no manual corrections (a lost paw stays lost; the benchmark "
         "corrects at truth after each major error): " + acc.format())
    stat = _status_counts(run)
    _say("      per-frame status: " + ", ".join(f"{k} {v}" for k, v in stat.items() if v))

    # 5. export
    _say("[5/5] exporting")
    exported = _export(trial, out / "export")
    for p in exported:
        _say(f"      {p}")
    _say(f"done in {time.perf_counter() - t_start:.0f} s. Trial: {trial}")
    _say(f"look at it: labrig info {trial}   |   labrig tui   |   labrig ls {out / 'data'}")
    return 0


def _handoff(trial: Path, data_dir: Path, bar):
    """The lab service's path: the worker finds the recorder's note, tracks, stores the run with provenance."""
    import functools
    from labrig.errors import TrackingError
    from labrig.service.status import trial_status
    from labrig.service.worker import WorkerSettings, track_store_now
    from labrig.track.pipeline import track_trial
    from labrig.store.trial import read_run_provenance, read_tracking_run
    done = [o for o in track_store_now(data_dir, WorkerSettings(poll=0.05, retries=1, options={"method": "full"},
                                                                track_fn=functools.partial(track_trial, progress=bar)))
            if Path(o.path).resolve() == Path(trial).resolve()]
    if not done or done[-1].outcome != "tracked":
        raise TrackingError(f"the lab worker did not track {trial}: {done[-1].message if done else 'not found'}")
    name = done[-1].run
    dt = float(read_run_provenance(trial, name).get("track_s", 0.0)) or 1e-9
    return name, read_tracking_run(trial, name), dt, trial_status(data_dir, [trial])[str(trial)]["state"]


def _dlt_error_px(coefs: np.ndarray, sim) -> float:
    """Median distance between the fitted and the true DLT projections of the paws' volume."""
    from labrig.geometry.dlt import project
    pts = sim.truth.xyz.reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    true = project(sim.calibration.coefs, pts)
    fit = project(coefs, pts)
    return float(np.median(np.linalg.norm(true - fit, axis=-1)))


def _status_counts(run) -> dict:
    from labrig.track.evaluate import own_side_mask
    from labrig.store.tracks import STATUS
    own = own_side_mask(_sides(run))
    st = np.asarray(run.status)[:, own]
    return {name: int((st == code).sum()) for name, code in STATUS.items()}


def _sides(run) -> list[str]:
    return default_camera_sides(len(run.camera_names))


def _export(trial: Path, outdir: Path) -> list[Path]:
    try:
        from labrig.export import export_trial
    except ImportError:
        return []
    paths = []
    for fmt in ("tidy", "gait"):
        paths.extend(p for p in export_trial(trial, fmt, outdir) if p not in paths)
    return paths
