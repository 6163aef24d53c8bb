"""Claims on a shared store: exclusive, renewed by heartbeats, taken over only from a gone worker."""
from __future__ import annotations

import json
import subprocess
import sys

from labrig.service.claims import ClaimBook, holds, read_claim


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def _books(tmp_path, lease=60.0):
    clock = Clock()
    a = ClaimBook(tmp_path, lease=lease, worker_id="A", clock=clock)
    b = ClaimBook(tmp_path, lease=lease, worker_id="B", clock=clock)
    return a, b, clock


def test_one_claim_per_trial(tmp_path):
    a, b, _ = _books(tmp_path)
    ca = a.claim("m1__s1__t1.h5")
    assert ca is not None and holds(ca.ref)
    assert b.claim("m1__s1__t1.h5") is None
    assert b.claim("m1__s1__t2.h5") is not None          # another trial is free
    a.release("m1__s1__t1.h5")
    assert read_claim(a.path("m1__s1__t1.h5")) is None
    assert b.claim("m1__s1__t1.h5") is not None


def test_a_live_worker_keeps_its_claim_by_heartbeats(tmp_path):
    a, b, clock = _books(tmp_path, lease=60.0)
    a.claim("k")
    for _ in range(10):                                   # 10 x 20 s: far beyond the lease
        assert b.claim("k") is None
        clock.t += 20.0
        assert a.heartbeat() == []
    assert holds(a.held["k"].ref)


def test_a_silent_claim_is_taken_over_after_the_lease_and_its_owner_learns_it(tmp_path):
    a, b, clock = _books(tmp_path, lease=60.0)
    ca = a.claim("k")
    assert b.claim("k") is None                           # first sight: start watching
    clock.t += 59.0
    assert b.claim("k") is None                           # not yet a lease of silence
    clock.t += 2.0
    cb = b.claim("k")
    assert cb is not None and holds(cb.ref) and not holds(ca.ref)
    assert a.heartbeat(force=True) == ["k"] and "k" not in a.held
    assert holds(cb.ref)                                  # the loser's heartbeat did not overwrite it


def test_a_claim_of_a_dead_process_on_this_host_is_taken_at_once(tmp_path):
    a, b, _ = _books(tmp_path)
    p = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = int(p.stdout)
    ca = a.claim("k")
    data = read_claim(ca.path)
    data["pid"] = dead
    ca.path.write_text(json.dumps(data))
    assert b.claim("k") is not None


def test_another_hosts_claim_is_not_judged_by_its_pid(tmp_path):
    a, b, clock = _books(tmp_path)
    ca = a.claim("k")
    data = read_claim(ca.path)
    data.update(host="rig-elsewhere", pid=999999999)
    ca.path.write_text(json.dumps(data))
    assert b.claim("k") is None
    clock.t += 61.0
    assert b.claim("k") is not None
