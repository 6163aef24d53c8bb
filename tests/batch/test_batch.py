"""Batch tracking over a session directory: skip tracked trials, parallel workers, resume, Dask."""
from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from labrig.track import batch, locking
from labrig.errors import ConfigError
from labrig.store.tracks import STATUS
from labrig.store.trial import list_tracking_runs, read_tracking_run, write_tracking_run
from tests.batch.fakes import column_tracker
from tests.export import synth

N = 6   # frames per trial


def _session(root: Path, n: int, init: bool = True) -> list[Path]:
    paths = []
    for k in range(n):
        d = root / "m1" / "s1" if k % 2 == 0 else root / "m2" / "s1"
        p = synth.make_trial(d / f"sim-t{k}.h5", n_frames=N, missing=((1, 2),), trial=f"t{k}")
        if init:
            p.with_name(f"{p.stem}.init.csv").write_text("camera,paw,frame,x,y\n")
        paths.append(p)
    return paths


def test_tracks_untracked_in_workers_and_skips_tracked(tmp_path):
    paths = _session(tmp_path, 4)
    write_tracking_run(paths[1], synth.tracking_run(N))          # already tracked
    paths[3].with_name(f"{paths[3].stem}.init.csv").unlink()     # no init file
    seen = []
    rep = batch.track_session(tmp_path, workers=2, track_fn=column_tracker,
                              progress=lambda d, t, r: seen.append((d, t, r.outcome)))
    out = {Path(r.path).name: r for r in rep.results}
    assert out["sim-t0.h5"].outcome == "tracked" and out["sim-t0.h5"].run == "run_001"
    assert out["sim-t2.h5"].outcome == "tracked"
    assert out["sim-t1.h5"].outcome == "skipped" and out["sim-t1.h5"].run == "run_001"
    assert out["sim-t3.h5"].outcome == "failed" and "no init file" in out["sim-t3.h5"].message
    assert [d for d, _, _ in seen] == [1, 2, 3, 4] and all(t == 4 for _, t, _ in seen)
    run = read_tracking_run(paths[0])
    assert run.method == "fake" and run.note.endswith("sim-t0.init.csv")
    expect = np.array([(f * 3) % synth.W for f in range(N)], np.float32)   # synth's bright column
    np.testing.assert_array_equal(run.xy[:, 0, 0, 0], expect)
    assert run.status[2, 1, 0] == STATUS["missing_frame"] and np.isnan(run.xy[2, 1, 0, 0])
    assert list_tracking_runs(paths[1]) == ["run_001"]                     # never re-tracked
    assert not list(tmp_path.rglob("*" + batch.LOCK_SUFFIX))
    again = batch.track_session(tmp_path, workers=2, track_fn=column_tracker)
    assert again.count("tracked") == 0 and again.count("skipped") == 3 and again.count("failed") == 1


def test_one_init_file_for_all_and_failures_do_not_stop_the_batch(tmp_path):
    paths = _session(tmp_path, 3, init=False)
    (tmp_path / "m1" / "s1" / "broken.h5").write_bytes(b"not hdf5 at all")
    init = tmp_path / "init.csv"
    init.write_text("camera,paw,frame,x,y\n")
    rep = batch.track_session(tmp_path, init_for=init, workers=1, track_fn=column_tracker,
                              options={"fail_names": ("sim-t1.h5",)})
    out = {Path(r.path).name: r for r in rep.results}
    assert out["broken.h5"].outcome == "failed" and "not a readable HDF5" in out["broken.h5"].message
    assert out["sim-t1.h5"].outcome == "failed" and "ValueError: synthetic failure" in out["sim-t1.h5"].message
    assert out["sim-t0.h5"].outcome == out["sim-t2.h5"].outcome == "tracked"
    assert list_tracking_runs(paths[1]) == []
    with pytest.raises(ConfigError, match="does not exist"):
        batch.track_session(tmp_path / "nope", track_fn=column_tracker)
    with pytest.raises(ConfigError, match="init file"):
        batch.track_session(tmp_path, init_for=tmp_path / "none.csv", track_fn=column_tracker)


def test_locks_live_and_stale(tmp_path):
    (p,) = _session(tmp_path, 1)
    lock = p.with_name(p.name + batch.LOCK_SUFFIX)
    import socket
    lock.write_text(f"{socket.gethostname()} {os.getpid()}\n")            # a live holder: this process
    r = batch.track_one(p, p.with_name(f"{p.stem}.init.csv"), column_tracker)
    assert r.outcome == "skipped" and "locked" in r.message and list_tracking_runs(p) == []
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    lock.write_text(f"{socket.gethostname()} {dead.pid}\n")               # left by a dead process
    r = batch.track_one(p, p.with_name(f"{p.stem}.init.csv"), column_tracker)
    assert r.outcome == "tracked" and not lock.exists()


def test_a_lock_of_an_exited_but_unreaped_process_is_stale(tmp_path):
    zombie = subprocess.Popen([sys.executable, "-c", "pass"])       # not waited for: a zombie once it exits
    try:
        for _ in range(500):
            if locking.is_zombie(zombie.pid):
                break
            time.sleep(0.01)
        assert locking.is_zombie(zombie.pid)
        lock = tmp_path / "t.h5.lock"
        lock.write_text(f"{socket.gethostname()} {zombie.pid}\n")
        assert locking.is_stale(lock)
        lock.write_text(f"{socket.gethostname()} {os.getpid()}\n")  # this process: alive
        assert not locking.is_stale(lock)
    finally:
        zombie.wait()


def test_interrupted_batch_resumes_without_half_runs(tmp_path):
    _session(tmp_path, 4)
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parents[2])!r})
        from labrig.track import batch
        from tests.batch.fakes import column_tracker
        def cb(d, t, r):
            print(d, r.outcome, flush=True)
        batch.track_session({str(tmp_path)!r}, workers=2, track_fn=column_tracker,
                            options={{"sleep": 1.0}}, progress=cb)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            start_new_session=True)
    first = proc.stdout.readline()                   # one trial done, others in flight or queued
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    for _ in range(500):                             # until the killed workers are gone too: killed again, as a
        try:                                         # worker forked while the first kill landed escapes it and
            os.killpg(proc.pid, signal.SIGKILL)      # would hold its trial's lock (a live batch, rightly skipped)
        except ProcessLookupError:
            break
        time.sleep(0.02)
    assert first.split()[1] == "tracked"
    done_before = sum(bool(list_tracking_runs(p)) for p in sorted(tmp_path.rglob("*.h5")))
    assert 1 <= done_before < 4
    rep = batch.track_session(tmp_path, workers=2, track_fn=column_tracker)
    assert rep.count("failed") == 0
    assert rep.count("skipped") == done_before and rep.count("tracked") == 4 - done_before
    for p in sorted(tmp_path.rglob("*.h5")):
        assert list_tracking_runs(p) == ["run_001"]
        assert read_tracking_run(p).n_frames == N


def test_run_batch_cli_glue(tmp_path, capsys):
    _session(tmp_path, 2)
    parser = argparse.ArgumentParser()
    parser.add_argument("trial")
    batch.add_batch_arguments(parser)
    args = parser.parse_args([str(tmp_path), "--workers", "1"])
    assert batch.run_batch(args, track_fn=column_tracker) == 0
    out = capsys.readouterr()
    assert "2 trials: 2 tracked, 0 skipped" in out.out and "2/2" in out.err
    args = parser.parse_args([str(tmp_path), "--workers", "0"])
    with pytest.raises(ConfigError, match="--workers"):
        batch.run_batch(args, track_fn=column_tracker)


def test_dask_missing_gives_install_hint(tmp_path, monkeypatch):
    _session(tmp_path, 1)
    monkeypatch.setitem(sys.modules, "dask", None)                       # import dask -> ImportError
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(ConfigError, match=r"pip install 'labrig\[dask\]'"):
        batch.track_session(tmp_path, dask=True, track_fn=column_tracker)


def test_dask_local_cluster(tmp_path):
    import dask.distributed  # noqa: F401  (installed by the test extra: a missing one fails)
    paths = _session(tmp_path, 2)
    rep = batch.track_session(tmp_path, dask=True, workers=1, track_fn=column_tracker)
    assert rep.count("tracked") == 2, [r.message for r in rep.results]
    assert all(list_tracking_runs(p) == ["run_001"] for p in paths)
