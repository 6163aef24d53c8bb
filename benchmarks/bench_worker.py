"""The lab worker (labrig.service): throughput against Dask worker processes, save-to-run delay, idle CPU.

Throughput: one store of small simulated trials (SimRig 640x220, written with
TrialWriter, the shipped calibration and an init file each), copied fresh for
every cluster size; ``LabWorker`` on a Dask LocalCluster of 1, 2 and 4
single-threaded worker processes, real tracker (method full). Each cluster is
warmed first (imports, JIT: one 12-frame trial tracked on every worker, not
stored) so the figure is steady-state. Reported as trials per hour of these
trials and as four-camera frames per second; the 2- and 4-process figures are
compared with the 1-process one measured in the same run, and 1 process is
measured again at the end (the machine is shared: the drift between the two).

Delay: a worker idles on a store (1 process, inbox polled every second, scan
every 30 s); trials are recorded through the real recorder into it (emulated
triggerbox, sim cameras), one after the other once the previous run is stored,
so the recorder's note is the handoff and no trial queues behind another. Delay = run
stored - trial saved (the note's time), split into pickup (claimed - saved)
and tracking.

Idle CPU: ``labrig worker`` as a subprocess on a store of 200 tiny finished
trials, after its first scan: CPU seconds per wall second of the labrig
process and of its Dask worker process, over 30 s (10 s quick).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from labrig.conventions import PAWS

W, H = 640, 220


def _write_trials(root: Path, n: int, frames: int, seed0: int = 0) -> list[Path]:
    from labrig.store.trial import TrialMeta
    from tests.service.sim_store import write_sim_trial
    return [write_sim_trial(root / "bench" / "s1" / f"sim-t{seed0 + k}.h5", seed=seed0 + k, frames=frames,
                            width=W, height=H, meta=TrialMeta("bench", "s1", f"t{seed0 + k}", "sim"))
            for k in range(n)]


def _warm(trial: str, init: str) -> bool:
    """Run on every Dask worker before timing: imports and JIT compilation of the tracker."""
    from labrig.track.pipeline import track_trial
    track_trial(trial, init, method="full")
    return True


def _throughput(tmp: Path, quick: bool) -> list[dict]:
    from labrig.service.executors import DaskExecutor
    from labrig.service.worker import LabWorker, WorkerSettings
    n_trials, frames = (2, 10) if quick else (8, 30)
    sizes = (1, 2) if quick else (1, 2, 4, 1)       # 1 again at the end: the machine's drift
    src = tmp / "src"
    _write_trials(src, n_trials, frames)
    warm = _write_trials(tmp / "warm", 1, 12, seed0=99)[0]
    rows, base = [], None
    for n in sizes:
        store = tmp / f"store{n}-{len(rows)}"
        shutil.copytree(src, store)
        ex = DaskExecutor(None, n)
        try:
            ex.client.wait_for_workers(n, timeout=120)
            ex.client.run(_warm, str(warm), str(warm.with_name(f"{warm.stem}.init.csv")))
            w = LabWorker(store, ex, WorkerSettings(poll=0.1, scan_interval=3600.0, options={"method": "full"}))
            t0 = time.perf_counter()
            out = w.run(until_idle=True, timeout=3600)
            dt = time.perf_counter() - t0
        finally:
            ex.close()
        ok = sum(o.outcome == "tracked" for o in out)
        if ok != n_trials:
            raise RuntimeError(f"{n} workers: {ok}/{n_trials} trials tracked: {[o.message for o in out]}")
        tph = 3600.0 * ok / dt
        base = base or tph
        rows.append({"benchmark": f"lab worker, {n} Dask worker process(es): trials per hour ({frames}-frame "
                                  f"trials)", "value": round(tph, 1), "unit": "trials/h",
                     "baseline": round(base, 1),
                     "note": f"{ok} trials in {dt:.1f} s = {ok * frames / dt:.2f} four-camera frames/s; "
                             f"x{tph / base:.2f} of 1 process; load avg {os.getloadavg()[0]:.1f} on "
                             f"{os.cpu_count()} cores"})
        shutil.rmtree(store, ignore_errors=True)
    return rows


def _delay(tmp: Path, quick: bool) -> list[dict]:
    from labrig.service.executors import DaskExecutor
    from labrig.service.worker import LabWorker, WorkerSettings
    from labrig.store.trial import read_run_provenance
    from tests.service.sim_store import record_trial
    store = tmp / "delay"
    store.mkdir()
    n, frames = (1, 10) if quick else (3, 30)
    warm = _write_trials(tmp / "warm2", 1, 12, seed0=98)[0]
    ex = DaskExecutor(None, 1)
    stop = threading.Event()
    try:
        ex.client.run(_warm, str(warm), str(warm.with_name(f"{warm.stem}.init.csv")))
        w = LabWorker(store, ex, WorkerSettings(poll=1.0, scan_interval=30.0, options={"method": "full"}))
        th = threading.Thread(target=w.run, args=(stop,), daemon=True)
        th.start()
        paths = []
        for k in range(n):          # one at a time: each finds the worker idle (no queueing behind another)
            paths.append(record_trial(store, f"d{k}", seed=k, frames=frames, width=W, height=H))
            t_end = time.monotonic() + 1800
            while time.monotonic() < t_end and sum(o.outcome == "tracked" for o in w.outcomes) <= k:
                time.sleep(0.5)
    finally:
        stop.set()
        th.join(60)
        ex.close()
    prov = [read_run_provenance(p, "run_001") for p in paths]
    delays = np.array([p["delay_s"] for p in prov])
    track = np.array([p["track_s"] for p in prov])
    pickup = np.array([_t(p["claimed"]) - _t(p["saved"]) for p in prov])
    return [{"benchmark": "save -> stored run: delay (median)", "value": round(float(np.median(delays)), 2),
             "unit": "s", "baseline": round(float(np.median(track)), 2),
             "note": f"{n} trials of {frames} frames recorded through the recorder; baseline = the tracking "
                     f"itself; pickup (saved -> claimed) median {np.median(pickup):.2f} s, max "
                     f"{pickup.max():.2f} s (inbox polled every 1 s, scan every 30 s)"}]


def _t(iso: str) -> float:
    import datetime as dt
    return dt.datetime.fromisoformat(iso).timestamp()


def _idle(tmp: Path, quick: bool) -> list[dict]:
    import psutil

    from labrig.service.scan import Classifier
    from labrig.store.trial import write_tracking_run
    from tests.export import synth
    store = tmp / "idle"
    n = 200
    for k in range(n):
        p = synth.make_trial(store / "m1" / f"s{k // 20}" / f"t{k}.h5", n_frames=4, missing=(), trial=f"t{k}")
        write_tracking_run(p, synth.tracking_run(4))
    cl = Classifier(store)
    t0 = time.perf_counter()
    cl.scan()
    cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    cl.scan()
    warm = time.perf_counter() - t0
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).resolve().parents[1]),
                                                        os.environ.get("PYTHONPATH", "")])}
    log = tmp / "idle-worker.log"
    with open(log, "w") as fh:
        proc = subprocess.Popen([sys.executable, "-m", "labrig.cli", "worker", str(store), "--workers", "1",
                                 "--log-level", "INFO"], env=env, stdout=fh, stderr=subprocess.STDOUT)
    try:
        me = psutil.Process(proc.pid)
        t_end = time.monotonic() + 300
        while "scan of" not in log.read_text() and time.monotonic() < t_end and proc.poll() is None:
            time.sleep(0.5)                               # start-up, LocalCluster, first scan
        time.sleep(5.0)
        span = 10.0 if quick else 60.0
        tree = [me] + me.children(recursive=True)
        c0 = {p.pid: sum(p.cpu_times()[:2]) for p in tree}
        time.sleep(span)
        c1 = {p.pid: sum(p.cpu_times()[:2]) for p in tree if p.is_running()}
    finally:
        proc.terminate()
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
    own = (c1[proc.pid] - c0[proc.pid]) / span
    total = sum(c1[k] - c0[k] for k in c1 if k in c0) / span
    return [{"benchmark": "lab worker idle CPU (labrig process)", "value": round(100 * own, 2), "unit": "% of a core",
             "baseline": "", "note": f"store of {n} tracked trials; inbox every 1 s, scan every 30 s; "
                                     f"with its Dask LocalCluster processes {100 * total:.2f} %; over {span:.0f} s after its "
                                     f"first scan"},
            {"benchmark": "store scan, 200 trials (first / cached)", "value": round(cold, 3), "unit": "s",
             "baseline": round(warm, 3), "note": "first scan opens every trial; later scans stat() only "
                                                 "the finished ones"}]


def run(quick: bool = False) -> list[dict]:
    with tempfile.TemporaryDirectory(dir=os.environ.get("LABRIG_BENCH_TMP")) as tmp:
        tmp = Path(tmp)
        return _throughput(tmp, quick) + _delay(tmp, quick) + _idle(tmp, quick)
