"""Issue 14, races: a second `labrig track` on a trial that another run holds refuses at once, before any
work, naming the holder; a lock left by a dead process is taken over."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import time

from labrig.cli import main
from labrig.store.trial import list_tracking_runs
from labrig.track.batch import LOCK_SUFFIX

from .test_commands import trial  # noqa: F401  (module fixture: a 30-frame synthetic trial)


def test_a_second_track_on_a_held_trial_refuses_before_any_work(trial, capsys):  # noqa: F811
    _, path, init, _ = trial
    before = list_tracking_runs(path)
    lock = f"{path}{LOCK_SUFFIX}"
    with open(lock, "w") as fh:                       # held by a live process: this one
        fh.write(f"{socket.gethostname()} {os.getpid()}\n")
    try:
        t0 = time.monotonic()
        assert main(["track", path, "--init", init, "--method", "slic2d"]) == 1
        took = time.monotonic() - t0
    finally:
        os.unlink(lock)
    err = capsys.readouterr().err
    assert "another labrig run holds" in err and "Traceback" not in err and took < 5.0
    assert list_tracking_runs(path) == before          # nothing tracked, nothing stored


def test_a_lock_left_by_a_dead_process_is_taken_over(trial, capsys):  # noqa: F811
    _, path, init, _ = trial
    dead = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True).stdout)
    lock = f"{path}{LOCK_SUFFIX}"
    with open(lock, "w") as fh:
        fh.write(f"{socket.gethostname()} {dead}\n")
    n = len(list_tracking_runs(path))
    assert main(["track", path, "--init", init, "--method", "slic2d"]) == 0
    assert len(list_tracking_runs(path)) == n + 1 and not os.path.exists(lock)
