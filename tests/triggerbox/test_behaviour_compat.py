"""Behaviour suite, Straw Lab v14 compatibility: the same tests on the emulator's labrig and Straw Lab
flavours and on the real firmware in simavr (and hardware where nothing needs observing).

- ``S1`` applies the latest ``T=`` (ICR1 and prescaler), also while running, as v14 does;
- ``N=`` sent in the boot-time name window (arduino-udev, 9600 baud) is stored;
- one bad checksum in the reply to the capability query (``I?``) or to exactly-N (``X=``) is retried
  before any conclusion;
- an unmodified v14 box (no ``X=``) emits pulses 0..N-1 by host-timed ``S2``; extra pulses are counted.
"""
from __future__ import annotations

import time

import pytest

from labrig.triggerbox import protocol as p
from tests.triggerbox.backends import falling_after, rising_after
from tests.triggerbox.test_behaviour import last_rx, wait_edges

KINDS = ["python", "python-strawlab", "simavr"]


@pytest.fixture(params=KINDS)
def kind(request):
    return request.param


def test_s1_applies_the_latest_timer_setting_while_running(kind, backend_factory):
    b = backend_factory(kind)
    box = b.box
    box.set_rate(100)                                   # /8, ICR1 19999
    box.synchronize()
    wait_edges(b, 0.0, 3)
    pre, icr1, actual = p.choose_timer(20.0)          # /64: the prescaler only changes at S1
    assert pre == 64
    n_s1 = len(b.rx_commands(b"S1"))
    box.send(p.cmd_timer(icr1, pre) + p.CMD_START)     # T= while running, then S1 (as the v14 host does)
    s1 = last_rx(b, b"S1", n_s1)
    rising = wait_edges(b, s1 + 0.03, 6)
    box.stop()
    assert len(rising) >= 6
    measured = (len(rising) - 1) / (rising[-1] - rising[0])
    assert measured == pytest.approx(actual, rel=1e-3), f"{measured:.2f} Hz after S1, wanted {actual:.2f} Hz"


def _name_window_box(kind, backend_factory, new: bytes):
    """A fresh box named the arduino-udev way: N= at 9600 baud in the boot window, then the host at 115200."""
    frame = b"N=" + new + f"{p.crc8_maxim(new):02X}".encode()

    def prepare(port):
        port.inner.baudrate = 9600
        port.write(frame)
        # the bytes are on the wire at 9600 (simavr's harness samples the pty's speed when it reads them)
        time.sleep(len(frame) * 10 / 9600 + (0.25 if kind == "simavr" else 0.02))
        port.inner.baudrate = 115200
    # the Straw Lab window lasts its whole boot delay; the labrig window until the first other byte
    return backend_factory(kind, prepare=prepare, **({"boot_delay": 1.0} if kind == "python-strawlab" else {}))


def test_name_set_in_the_boot_window_is_stored(kind, backend_factory):
    new = b"rig9\0\0\0\0"
    b = _name_window_box(kind, backend_factory, new)
    assert b.box.version == 14
    assert b.box.get_name() == "rig9"


def test_capability_query_retried_after_a_bad_checksum(kind, backend_factory):
    b = backend_factory(kind, prepare=lambda port: port.corrupt_packet(b"I"))
    want = 0 if kind == "python-strawlab" else p.LABRIG_EXTENSION
    assert b.box.extensions == want, "one garbled I reply decided the firmware"
    if want:
        assert b.box._framer.dropped >= 1             # the garbled reply was seen and skipped


def test_exactly_n_retried_after_a_bad_checksum(kind, backend_factory):
    if kind == "python-strawlab":
        pytest.skip("the Straw Lab firmware has no X= (see the host-stop test)")
    b = backend_factory(kind)
    box = b.box
    box.set_rate(500)
    box.port.corrupt_packet(b"X")
    box.pulses(25, wait=True, timeout=5.0)
    time.sleep(0.05)
    assert box.query()[1] == 25


def test_unmodified_v14_box_stops_after_n_by_host_s2(kind, backend_factory):
    """No X=: S1, then S2 from the host right after pulse N-1. Every electrical pulse is accounted for."""
    kw = {} if kind == "python-strawlab" else {"use_extensions": False, "first_pulse_count": 0}
    if kind == "simavr":
        kw.update(realtime=True, speed=0.5)
    b = backend_factory(kind, **kw)
    box = b.box
    assert box.extensions == 0
    box.set_rate(250)
    box.query()                                       # a round trip: set_rate's S1 is in the device's log
    n = 40
    n_s1 = len(b.rx_commands(b"S1"))
    box.pulses(n, wait=True, timeout=10.0)
    final = box.host_stop.final_count
    target = n + int(box.first_pulse_count)
    assert final >= target and box.query()[1] == final
    time.sleep(0.05)
    assert box.query()[1] == final, "the box stays stopped"
    last_rx(b, b"S1", n_s1)
    s1 = b.rx_commands(b"S1")[n_s1]                   # the trial's S1 (a restart after an early S2 may follow)
    edges = b.edges()
    rising = rising_after(edges, s1)
    falling = falling_after(edges, rising[0])   # (Straw Lab S0 leaves D9 as it was: a high pin falls after S1)
    extra = final - target
    assert len(falling) == n + extra, (len(rising), len(falling), extra)
    if kind == "simavr":
        # simavr reads TCNT1 = 0 from a stopped timer, so a pulse cut by a late S2 (high when stopped)
        # cannot be told from one stopped in the gap there; on silicon and in the emulator it is
        # let finish and counted. simavr also drives D9 high at every timer restart.
        assert len(rising) - (n + extra) in ((0, 1) if not box.host_stop.restarts else (0, 1, 2))
    else:
        assert len(rising) == n + extra and edges[-1][1] == 0, "every electrical pulse is counted"
    print(f"\n{kind}: host stop after {n} pulses at 250 Hz: {extra} extra pulse(s), "
          f"{box.host_stop.restarts} restart(s)")


@pytest.mark.parametrize("at", [10, 36])          # far from the end (coarse wait) and in the final wait
def test_a_host_stop_during_the_train_is_final(kind, backend_factory, at):
    """A cancelled trial: the host's S2 before pulse N-1 stops the box for good (the host-timed stop
    must not take the short count for its own early S2 and start the box again)."""
    kw = {} if kind == "python-strawlab" else {"use_extensions": False, "first_pulse_count": 0}
    if kind == "simavr":
        kw.update(realtime=True, speed=0.5)
    b = backend_factory(kind, **kw)
    box = b.box
    box.set_rate(250)
    box.query()
    n = 40
    box.pulses(n)
    t_end = time.monotonic() + 5.0
    while box.query()[1] - box.first_pulse_count < at and time.monotonic() < t_end:
        time.sleep(0.001)
    box.stop()
    stopped = box.query()[1]
    time.sleep(n / 250 + 0.15)                         # past where the train would have ended
    assert box.query()[1] == stopped < n + box.first_pulse_count, "the box stays stopped"
    assert box.host_stop.restarts == 0
