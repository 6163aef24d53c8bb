"""The Python firmware model over explicit time: exact, instant checks of the state machine."""
from __future__ import annotations

import numpy as np
import pytest

from labrig.triggerbox import protocol as p
from labrig.triggerbox.emulator import FirmwareEmulator


def rising(e, t0=0.0):
    return [t for t, lv in e.edges if lv == 1 and t >= t0]


def test_boots_running_at_25hz_with_pulse_zero_at_start():
    e = FirmwareEmulator(t0=0.0)
    got = []
    e.add_pulse_listener(lambda i, t: got.append((i, t)))
    e.advance(1.0)
    assert got[0] == (0, 0.0)
    assert [i for i, _ in got] == list(range(len(got)))
    assert got[1][1] == pytest.approx((p.BOOT_ICR1 + 1) * 64 / 16e6)
    assert e.led == 0


@pytest.mark.parametrize("hz", [25, 100, 250, 500])
def test_rates_exact_and_counts_match_edges(hz):
    e = FirmwareEmulator(t0=0.0)
    pre, icr1, actual = p.choose_timer(hz)
    e.handle(b"S0" + p.cmd_timer(icr1, pre) + b"S1", 0.5)
    e.advance(1.5)
    r = rising(e, 0.5)
    assert (len(r) - 1) / (r[-1] - r[0]) == pytest.approx(actual, rel=1e-9)
    pk = p.decode_packet(e.handle(b"P\x01", 1.5))
    falls = [t for t, lv in e.edges if lv == 0 and t > 0.5]
    assert pk.count == len(falls)
    assert int(p.pulse_phase(pk.count, pk.tcnt, icr1)) == len(r) - 1


def test_s2_pauses_s1_resumes_s0_resets():
    e = FirmwareEmulator(t0=0.0)
    e.handle(b"S2", 0.1)
    c = p.decode_packet(e.handle(b"P\x00", 0.2))
    e.advance(0.5)
    later = p.decode_packet(e.handle(b"P\x00", 0.5))
    assert (later.count, later.tcnt) == (c.count, c.tcnt) and e.led == 1
    e.handle(b"S1", 0.5)
    e.advance(0.7)
    assert p.decode_packet(e.handle(b"P\x00", 0.7)).count > c.count
    e.handle(b"S0", 0.7)
    pk = p.decode_packet(e.handle(b"P\x00", 0.71))
    assert (pk.count, pk.tcnt, e.level, e.edge_index) == (0, 0, 0, 0)


def test_exactly_n_stops_after_the_nth_falling_edge():
    e = FirmwareEmulator(t0=0.0)
    e.handle(b"S0" + p.cmd_timer(3999, 8), 0.0)
    ack = p.decode_packet(e.handle(p.cmd_stop_after(25, 9), 0.0))
    assert (ack.header, ack.value) == ("X", 9)
    e.handle(b"S1", 0.1)
    e.advance(2.0)
    assert len(rising(e, 0.1)) == 25 and e.count == 25 and not e.running and e.level == 0


def test_prescaler_applies_at_next_start_icr1_at_once():
    e = FirmwareEmulator(t0=0.0)
    e.handle(p.cmd_timer(4999, 8), 0.0)          # running at /64: ICR1 now, /8 later
    assert (e.prescaler, e.icr1) == (64, 4999)
    e.handle(b"S2S1", 0.1)
    assert e.prescaler == 8


def test_resync_after_garbage_and_abandoned_partial_command():
    e = FirmwareEmulator(t0=0.0)
    assert e.handle(b"\x00\xffZV?", 0.0)[:2] == b"V\x07"
    assert e.handle(b"T=\x10", 0.1) == b""
    assert e.handle(b"V?", 0.3)[:2] == b"V\x07"         # > 50 ms later: the T= was dropped
    assert e.icr1 == p.BOOT_ICR1


def test_strawlab_flavour_first_count_is_not_a_pulse_and_boot_window_loses_input():
    e = FirmwareEmulator("strawlab", t0=0.0)
    assert e.handle(b"V?", 1.0) == b""                  # 9600-baud name handshake window
    assert e.handle(b"I?", 6.0) == b""                  # no labrig additions
    e.handle(b"S0S1", 6.0)
    e.advance(7.0)
    assert e.count == len(rising(e, 6.0)) + 1


def test_name_storage_checks_crc():
    e = FirmwareEmulator(t0=0.0)
    e.handle(p.cmd_set_name("box2"), 0.0)
    reply = e.handle(b"N?", 0.0)
    assert p.decode_name(reply[:8], reply[8:]) == "box2"
    e.handle(b"N=" + p.encode_name("evil") + b"00", 0.0)
    reply = e.handle(b"N?", 0.0)
    assert p.decode_name(reply[:8], reply[8:]) == "box2"


def test_name_window_after_reset_answers_n_query_then_any_command_ends_it():
    e = FirmwareEmulator(t0=0.0)
    reply = e.handle(b"N?", 0.5)                             # arduino-udev style, before the switch
    assert reply[:8] == b"labrig\0\0" and reply[8:] == f"{p.crc8_maxim(reply[:8]):X}".encode()
    assert e.handle(b"V?", 0.6)[:2] == b"V\x07"                # a command ends the window and runs
    e2 = FirmwareEmulator(t0=0.0)
    assert e2.handle(b"S2", 6.0) == b"" and not e2.running     # after 5 s the window is over anyway


@pytest.mark.parametrize("flavor,wait", [("labrig", 0.5e-6), ("strawlab", (0x10000 - 30000) * 0.5e-6)])
def test_lowering_icr1_below_tcnt1_while_running(flavor, wait):
    """labrig wraps at the next tick; the Straw Lab firmware lets TCNT1 run on to 0xFFFF first."""
    e = FirmwareEmulator(flavor, t0=0.0, boot_delay=0)
    e.handle(b"V?S2" + p.cmd_timer(39999, 8) + b"S1", 0.0)    # 50 Hz at /8
    e.advance(0.015)
    assert e.tcnt == 30000
    e.handle(p.cmd_timer(19999, 8), 0.015)                      # 100 Hz
    e.advance(0.2)
    r = rising(e, 0.015)
    assert r[0] - 0.015 == pytest.approx(wait, abs=1e-9)
    assert np.allclose(np.diff(r), 0.010)
