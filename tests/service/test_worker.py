"""The lab worker in this process (InlineExecutor): handoff, states, provenance, retries, restart, two workers."""
from __future__ import annotations

import json
import socket
import subprocess
import sys
import threading
from pathlib import Path

import pandas as pd
import pytest

from labrig import __version__
from labrig.cli import main
from labrig.store.inbox import drain, notify_saved
from labrig.service.claims import ClaimBook, ClaimRef
from labrig.service.executors import InlineExecutor
from labrig.service.scan import Classifier
from labrig.service.state import subdir, trial_key
from labrig.service.status import store_status
from labrig.service.task import ClaimLostError, track_and_store
from labrig.service.worker import LabWorker, WorkerSettings
from labrig.store.trial import list_tracking_runs, read_run_provenance
from tests.export import synth
from tests.service.store_helpers import INIT, record
from tests.service.trackers import failing_tracker, quick_tracker, reading_tracker


def _trial(store: Path, name: str, init: bool = True) -> Path:
    p = synth.make_trial(store / "m1" / "s1" / f"sim-{name}.h5", n_frames=8, missing=(), trial=name)
    if init:
        p.with_name(f"{p.stem}.init.csv").write_text(INIT)
    return p


def _worker(store, track_fn=quick_tracker, **kw) -> LabWorker:
    kw.setdefault("poll", 0.01)
    return LabWorker(store, InlineExecutor(), WorkerSettings(track_fn=track_fn, **kw))


def _state(store, path) -> str:
    return {r["path"]: r["state"] for r in store_status(store)}[str(path)]


def test_a_recorded_trial_is_tracked_once_with_its_provenance_and_listed_done(tmp_path, capsys):
    store = tmp_path / "data"
    store.mkdir()
    (path,) = record(store, ["t1"], frames=30)
    assert len(list((store / ".labrig" / "inbox").glob("*.json"))) == 1      # the recorder's note
    assert _state(store, path) == "queued"
    out = _worker(store, scan_interval=3600.0).run(until_idle=True, timeout=120)
    assert [(o.outcome, o.run) for o in out] == [("tracked", "run_001")]
    assert list_tracking_runs(path) == ["run_001"]
    prov = read_run_provenance(path, "run_001")
    assert prov["worker_host"] == socket.gethostname() and prov["labrig_version"] == __version__
    assert prov["init_file"].endswith("simrig-t1.init.csv") and len(prov["init_sha256"]) == 64
    assert prov["template_file"].endswith("default_templates.npz") and len(prov["template_sha256"]) == 64
    assert prov["frames"] == 30 and prov["delay_s"] >= prov["track_s"] >= 0 and prov["attempt"] == 1
    assert _worker(store).run(until_idle=True, timeout=120) == []              # nothing left: not again
    assert main(["ls", str(store)]) == 0
    assert "done run_001" in capsys.readouterr().out
    assert main(["ls", str(store), "--csv"]) == 0
    df = pd.read_csv(__import__("io").StringIO(capsys.readouterr().out))
    row = df.iloc[0]
    assert row["state"] == "done run_001" and row["run_host"] == socket.gethostname()
    assert row["run_labrig_version"] == __version__ and row["run_template"].endswith(".npz")
    assert float(row["run_delay_s"]) >= 0 and "run_track_s" in df.columns


def test_without_autostart_a_trial_waits_for_init_then_is_tracked_when_it_appears(tmp_path):
    store = tmp_path / "data"
    p = _trial(store, "a", init=False)
    q = synth.make_trial(store / "m1" / "s1" / "sim-b.h5.partial", n_frames=4, missing=(), trial="b")
    assert main(["ls", str(p)]) == 0
    assert not (store / ".labrig").exists()                  # listing a store never writes into it
    w = _worker(store, scan_interval=0.0, autostart=False)
    assert w.run(until_idle=True, timeout=120) == []
    assert list_tracking_runs(p) == [] and not p.with_suffix(".auto-init.csv").exists()
    assert q.exists() and str(q) not in {r["path"] for r in store_status(store)}   # not a finished trial
    p.with_name(f"{p.stem}.init.csv").write_text(INIT)
    out = w.run(until_idle=True, timeout=120)                                    # found by the scan, no note
    assert [o.outcome for o in out] == ["tracked"] and _state(store, p) == "done run_001"


def test_an_unsure_automatic_start_marks_needs_clicks_without_failing_then_the_init_file_is_used(tmp_path):
    store = tmp_path / "data"
    p = _trial(store, "a", init=False)               # synthetic frames: no paw-coloured blobs to find
    assert _state(store, p) == "queued (automatic start)"
    w = _worker(store, scan_interval=0.0)
    out = w.run(until_idle=True, timeout=120)
    assert [o.outcome for o in out] == ["needs clicks"] and list_tracking_runs(p) == []
    state = _state(store, p)
    assert state == "needs clicks: front_right, hind_right, front_left, hind_left"
    assert p.with_suffix(".auto-init.csv").exists()          # the sure paws (none here) as a start
    rows = {r["path"]: r for r in store_status(store)}
    assert rows[str(p)]["attempts"] == "" and rows[str(p)]["last_error"] == ""   # not a failed attempt
    assert _worker(store, scan_interval=0.0).run(until_idle=True, timeout=120) == []   # not tried again
    p.with_name(f"{p.stem}.init.csv").write_text(INIT)         # the user's clicks
    out = _worker(store, scan_interval=0.0).run(until_idle=True, timeout=120)
    assert [o.outcome for o in out] == ["tracked"] and _state(store, p) == "done run_001"
    assert read_run_provenance(p, "run_001")["init_file"].endswith("sim-a.init.csv")


def test_a_trial_without_init_is_tracked_from_the_automatic_start(tmp_path):
    from tests.service.sim_store import record_trial
    store = tmp_path / "data"
    store.mkdir()
    p = record_trial(store, "auto", seed=4, frames=3, width=2048, height=700, init=False)
    out = _worker(store, scan_interval=0.0).run(until_idle=True, timeout=120)
    assert [o.outcome for o in out] == ["tracked"], out
    prov = read_run_provenance(p, "run_001")
    assert prov["init_file"] == "automatic start (simrig-auto.auto-init.csv)" and len(prov["init_sha256"]) == 64
    run = __import__("labrig.store.trial", fromlist=["read_tracking_run"]).read_tracking_run(p, "run_001")
    assert "init=" in run.note and "None" not in run.note      # the tracker was given the found points


def test_failed_attempts_are_bounded_and_their_error_stored(tmp_path):
    store = tmp_path / "data"
    p = _trial(store, "a")
    out = _worker(store, failing_tracker, retries=3, backoff=0.0, scan_interval=0.0).run(until_idle=True,
                                                                                        timeout=120)
    assert [o.outcome for o in out] == ["failed"] * 3
    state = _state(store, p)
    assert state.startswith("failed: RuntimeError: synthetic tracker failure")
    assert _worker(store, failing_tracker, retries=3).run(until_idle=True, timeout=120) == []   # given up
    rows = {r["path"]: r for r in store_status(store)}
    assert rows[str(p)]["attempts"] == 3
    assert main(["worker", str(store), "--retry-failed", "--until-idle", "--tracker",
                 "tests.service.trackers:quick_tracker", "--workers", "1", "--poll", "0.05"]) == 0
    assert list_tracking_runs(p) == ["run_001"] and _state(store, p) == "done run_001"


def test_a_trial_claimed_by_a_dead_worker_is_picked_up_after_a_restart(tmp_path):
    store = tmp_path / "data"
    p = _trial(store, "a")
    dead = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True).stdout)
    book = ClaimBook(subdir(store, "claims"), worker_id="old")
    c = book.claim(trial_key(store, p))
    data = json.loads(c.path.read_text())
    c.path.write_text(json.dumps({**data, "pid": dead}))
    assert _state(store, p) == f"running on {socket.gethostname()}"
    out = _worker(store, lease=3600.0).run(until_idle=True, timeout=120)   # not by the lease: at once
    assert [o.outcome for o in out] == ["tracked"] and list_tracking_runs(p) == ["run_001"]


def test_a_task_whose_claim_was_taken_over_stores_nothing(tmp_path):
    store = tmp_path / "data"
    p = _trial(store, "a")
    book = ClaimBook(subdir(store, "claims"), worker_id="new")
    book.claim(trial_key(store, p))
    stale = ClaimRef(str(book.path(trial_key(store, p))), "token-of-a-worker-presumed-dead")
    with pytest.raises(ClaimLostError):
        track_and_store(str(p), str(p.with_name(f"{p.stem}.init.csv")), stale, {}, quick_tracker)
    assert list_tracking_runs(p) == []


def test_two_workers_on_one_store_track_each_trial_once(tmp_path):
    store = tmp_path / "data"
    paths = [_trial(store, f"t{k}") for k in range(6)]
    for p in paths:
        notify_saved(p, store)
    outs: list = []

    def go(name):
        w = LabWorker(store, InlineExecutor(), WorkerSettings(track_fn=slow, poll=0.01, scan_interval=0.0))
        w.book.worker_id = name
        outs.extend(w.run(until_idle=True, timeout=120))

    threads = [threading.Thread(target=go, args=(n,)) for n in ("A", "B")]
    for t in threads:
        t.start()
    for t in threads:
        t.join(90)
    assert [list_tracking_runs(p) for p in paths] == [["run_001"]] * 6
    assert sorted(o.path for o in outs if o.outcome == "tracked") == sorted(map(str, paths))


def slow(reader, init, **options):
    return reading_tracker(reader, init, seconds=0.1)


def test_notes_name_the_trial_and_a_bad_note_is_dropped(tmp_path):
    store = tmp_path / "data"
    p = _trial(store, "a")
    note = notify_saved(p, store)
    assert note is not None and note.parent == store / ".labrig" / "inbox"
    (note.parent / "junk.json").write_text("{not json")
    got = drain(store)
    assert [q for q, _ in got] == [p] and list(note.parent.iterdir()) == []
    assert Classifier(store).classify(p).state == "queued"
