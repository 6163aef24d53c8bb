"""The lab service as a lab runs it: a separate `dask scheduler`, two `dask worker` processes and
`labrig worker` (all on 127.0.0.1); three trials recorded into the store; one Dask worker killed while
it tracks a trial. Every trial must end with exactly one run, stored by the surviving worker.

Bounded everywhere (generous timeouts for a loaded 2-core machine); every process is killed at the end.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from labrig.errors import TrialFileError
from labrig.service.status import store_status
from labrig.store.trial import list_tracking_runs, read_run_provenance
from tests.service.store_helpers import record

ROOT = Path(__file__).resolve().parents[2]
START_S, RUN_S = 180.0, 240.0


def _wait(what, cond, timeout, procs=()):
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        got = cond()
        if got:
            return got
        for name, p in procs:
            if p.poll() is not None:
                raise AssertionError(f"{name} exited ({p.returncode}) while waiting for {what}")
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


@pytest.mark.slow
def test_three_trials_tracked_once_each_with_a_dask_worker_killed_midway(tmp_path):
    from distributed import Client
    store = tmp_path / "data"
    store.mkdir()
    logs = tmp_path / "logs"
    logs.mkdir()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
           "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    sched_file = tmp_path / "scheduler.json"
    procs: dict[str, subprocess.Popen] = {}

    def start(name, argv):
        out = open(logs / f"{name}.log", "w")
        procs[name] = subprocess.Popen(argv, env=env, cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT,
                                       start_new_session=True)

    client = None
    try:
        start("scheduler", [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                            "--no-dashboard", "--scheduler-file", str(sched_file)])
        _wait("the scheduler file", lambda: sched_file.exists() and sched_file.stat().st_size > 0, START_S,
              [("scheduler", procs["scheduler"])])
        for w in ("w1", "w2"):
            start(w, [sys.executable, "-m", "dask", "worker", "--scheduler-file", str(sched_file),
                      "--host", "127.0.0.1", "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", w,
                      "--death-timeout", "120"])
        client = Client(scheduler_file=str(sched_file), timeout="60s")
        client.wait_for_workers(2, timeout=START_S)
        address = json.loads(sched_file.read_text())["address"]
        start("labrig-worker", [sys.executable, "-m", "labrig.cli", "worker", str(store), "--scheduler", address,
                                "--tracker", "tests.service.trackers:reading_tracker", "--poll", "0.2",
                                "--scan-interval", "5", "--lease", "20", "--log-level", "INFO"])

        first = record(store, ["t1", "t2"], frames=40)

        def busy_worker():
            proc = client.processing()
            names = {a: i["name"] for a, i in client.scheduler_info()["workers"].items()}
            for addr, keys in proc.items():
                ours = [k for k in keys if str(k).startswith("labrig-track-")]
                if ours:
                    return names[addr], addr, ours[0]
            return None

        victim, victim_addr, key = _wait("a Dask worker tracking a trial", busy_worker, RUN_S,
                                         [("labrig worker", procs["labrig-worker"])])
        os.kill(procs[victim].pid, signal.SIGKILL)
        procs[victim].wait(30)
        killed_trial = next(p for p in first if p.name in key)
        third = record(store, ["t3"], frames=40)
        paths = first + third

        def all_done():
            try:
                return all(list_tracking_runs(p) for p in paths) and paths
            except TrialFileError:                       # a worker is writing a run into it right now
                return None

        _wait("all three trials tracked", all_done, RUN_S, [("labrig worker", procs["labrig-worker"])])
        time.sleep(6.0)                                  # one more scan: nothing is tracked twice
        assert [list_tracking_runs(p) for p in paths] == [["run_001"]] * 3
        states = {r["path"]: r["state"] for r in store_status(store)}
        assert [states[str(p)] for p in paths] == ["done run_001"] * 3
        survivor = next(a for a, i in client.scheduler_info()["workers"].items() if i["name"] != victim)
        prov = read_run_provenance(killed_trial, "run_001")
        assert prov["dask_worker"] == survivor != victim_addr     # re-run on the surviving worker
        assert {read_run_provenance(p, "run_001")["dask_worker"] for p in third} == {survivor}
        assert procs["labrig-worker"].poll() is None
    finally:
        if client is not None:
            client.close()
        for name, p in procs.items():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for name, p in procs.items():
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(10)
        for f in sorted(logs.glob("*.log")):
            print(f"---- {f.name}\n{f.read_text()[-3000:]}")
