"""The triggerbox behaviour suite: the same tests against every backend (see conftest.py).

Device-side facts (D9 edges, command arrival, packet departure) are read in the
device's own time base: exact emulated time for the Python emulator and for
simavr (cycle / 16 MHz); hardware runs the tests that need no observation of D9.
"""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from labrig.errors import DeviceDisconnectedError, DeviceError
from labrig.triggerbox import protocol as p
from tests.triggerbox.backends import falling_after, rising_after


def need_observable(backend):
    if not backend.observable:
        pytest.skip(f"{backend.name}: D9 edges are not observable")


def wait_edges(backend, t0: float, n: int, timeout: float = 8.0) -> list[float]:
    deadline = time.monotonic() + timeout
    while True:
        r = rising_after(backend.edges(), t0)
        if len(r) >= n or time.monotonic() > deadline:
            return r
        time.sleep(0.02)


def last_rx(backend, cmd: bytes = b"S0", before: int = 0, timeout: float = 3.0) -> float:
    """Device time of the latest ``cmd``, waiting until more than ``before`` of them arrived."""
    deadline = time.monotonic() + timeout
    while True:
        times = backend.rx_commands(cmd)
        if len(times) > before:
            return times[-1]
        assert time.monotonic() < deadline, f"the device never received {cmd!r}"
        time.sleep(0.01)


def count_rx(backend, cmd: bytes = b"S0") -> int:
    return len(backend.rx_commands(cmd)) if backend.observable else 0


S0_LATENCY_S = 1e-3     # device time from a command's last byte to its execution, at most


def last_s0(backend) -> float:
    return last_rx(backend, b"S0")


def start_ref(backend, s0: float, timeout: float = 3.0) -> float:
    """Device time of the first S1 after the S0 at ``s0``: pulse 0 rises after it, and any
    falling edge S0 itself forced is before it."""
    deadline = time.monotonic() + timeout
    while True:
        later = [t for t in backend.rx_commands(b"S1") if t > s0]
        if later:
            return later[0]
        assert time.monotonic() < deadline, "the device never received S1 after S0"
        time.sleep(0.01)


def raw_exchange(box, data: bytes, nbytes: int, timeout: float = 1.0) -> bytes:
    """Send bytes straight to the port and read nbytes back (no client framing)."""
    with box._lock:
        box.port.write(data)
        buf, deadline = bytearray(), time.monotonic() + timeout
        while len(buf) < nbytes and time.monotonic() < deadline:
            box.port.timeout = 0.05
            buf += box.port.read(nbytes - len(buf))
        return bytes(buf)


def test_version_reply(backend):
    box = backend.box
    assert box.version == p.PROTOCOL_VERSION
    pkt = p.decode_packet(raw_exchange(box, b"V?", 10))
    assert (pkt.header, pkt.value) == ("V", 14)
    if backend.name != "hardware":
        assert box.extensions == p.LABRIG_EXTENSION and box.first_pulse_count == 0


@pytest.mark.parametrize("hz", [25, 100, 250, 500])
def test_rate_measured_on_d9(backend, hz):
    need_observable(backend)
    box = backend.box
    actual = box.set_rate(hz)
    prescaler, icr1, _ = p.choose_timer(hz)
    assert actual == pytest.approx(p.F_CPU / (prescaler * (icr1 + 1)), rel=1e-12)
    n0 = count_rx(backend)
    box.synchronize()
    s0 = start_ref(backend, last_rx(backend, b"S0", n0))
    rising = wait_edges(backend, s0, 12)
    box.stop()
    assert len(rising) >= 12, f"only {len(rising)} pulses seen at {hz} Hz"
    measured = (len(rising) - 1) / (rising[-1] - rising[0])
    assert abs(measured - hz) / hz < 1e-4, f"measured {measured} Hz for {hz} Hz"
    assert abs(measured - actual) / actual < 1e-5      # edges are instruction-granular in simavr
    falling = falling_after(backend.edges(), rising[1])
    widths = np.array(falling[:len(rising) - 2]) - np.array(rising[1:len(rising) - 1])
    assert np.allclose(widths, 1001 * prescaler / p.F_CPU, rtol=0.01)


def test_counts_equal_edges_including_first_pulse(backend):
    need_observable(backend)
    box = backend.box
    box.set_rate(250)
    n0 = count_rx(backend)
    box.synchronize()
    s0 = start_ref(backend, last_rx(backend, b"S0", n0))
    replies = []
    for k in range(20):                 # 20 samples at phases that do not repeat with the 4 ms period
        time.sleep(0.013 + 0.0007 * (k % 5))
        _, count, tcnt, _ = box.query()
        replies.append((count, tcnt))
    box.stop()
    edges = backend.edges()
    rising, falling = rising_after(edges, s0), falling_after(edges, s0)
    sent = {(pk.count, pk.tcnt): t for t, pk in backend.packets() if pk.header == "P"}
    checked = 0
    for count, tcnt in replies:
        t = sent[(count, tcnt)]
        if min((abs(t - e) for e, _ in edges), default=1.0) < 100e-6:
            continue                        # latched within a few ticks of an edge: skip
        n_rise = sum(1 for e in rising if e < t)
        n_fall = sum(1 for e in falling if e < t)
        assert count == n_fall, "the count is the number of falling edges"
        index = box.pulse_count_to_index(count, tcnt)
        assert int(np.floor(index)) == n_rise - 1, "pulse index k is the k-th rising edge (0-based)"
        checked += 1
    assert checked >= 8


def wait_count(box, target: int, timeout: float = 10.0) -> int:
    """Poll until the firmware count reaches target (device time may run slower than host time)."""
    deadline = time.monotonic() + timeout
    while True:
        count = box.query()[1]
        if count >= target or time.monotonic() > deadline:
            return count
        time.sleep(0.01)


def test_s0_s1_s2_semantics(backend):
    box = backend.box
    box.set_rate(250)
    box.synchronize()
    assert wait_count(box, 11) >= 11
    box.stop()                                           # S2: pause, keep count and TCNT1
    time.sleep(0.02)
    _, c1, t1, _ = box.query()
    time.sleep(0.1)
    _, c2, t2, _ = box.query()
    assert c1 >= 11 and (c1, t1) == (c2, t2)
    box.start()                                          # S1 after S2: continues, no reset
    assert wait_count(box, c2 + 10) >= c2 + 10
    box.reset()                                          # S0: stop, count = 0, TCNT1 = 0
    time.sleep(0.05)
    _, c4, t4, _ = box.query()
    assert (c4, t4) == (0, 0)
    if backend.observable:
        edges = backend.edges()
        s0 = last_s0(backend)
        # s0 is when the command's last byte reached the UART; the main loop executes it
        # within a few tens of us (up to a packet's transmission): a pulse the timer started
        # in that window is not one after S0, the next one (4 ms later at 250 Hz) would be
        assert edges[-1][1] == 0 and not rising_after(edges, s0 + S0_LATENCY_S), "D9 is low and quiet after S0"
        n1 = count_rx(backend, b"S1")
        box.start()
        s1 = last_rx(backend, b"S1", n1)
        first = wait_edges(backend, s1, 1)[0]
        assert 0 <= first - s1 < 1e-3, "the first pulse follows S1 within a millisecond"
        box.stop()


def test_exactly_n_pulses(backend):
    box = backend.box
    if not box.extensions:
        with pytest.raises(DeviceError, match="exactly N"):
            box.pulses(10)
        return
    box.set_rate(500)
    for n in (37, 5):
        box.pulses(n, wait=True, timeout=5.0)
        time.sleep(0.05)
        _, count, tcnt, _ = box.query()
        assert count == n and box.running is False
        time.sleep(0.05)
        assert box.query()[1:3] == (count, tcnt), "the timer stays stopped"
        if backend.observable:
            s0 = start_ref(backend, last_s0(backend))
            edges = backend.edges()
            assert len(rising_after(edges, s0)) == n == len(falling_after(edges, s0))
            assert edges[-1][1] == 0


def test_garbage_and_truncated_packets(backend):
    box = backend.box
    box.port.insert(b"\x00\xffP\x07garbage\x13V\x07")      # fake headers included
    _, c0, _, _ = box.query()
    box.port.drop(3, 7)                                      # next reply truncated to 3 bytes
    _, c1, _, _ = box.query()
    box.port.insert(p.encode_packet("P", 0x55, 1, 2)[:6])    # half a stale packet, then garbage
    box.port.insert(b"\xaa" * 5)
    _, c2, _, _ = box.query()
    assert c0 <= c1 <= c2
    assert box._framer.dropped > 0
    box.send(b"\x00\xffZZ\x13")                              # garbage to the device
    box.send(b"T=\x10")                                      # a truncated command: abandoned after 50 ms
    time.sleep(0.12)
    if backend.name == "simavr":  # simavr on a loaded machine may run slower than real time: wait for
        t_cmd = last_rx(backend, b"T=\x10")                  # 60 ms of device time (the box is running)
        deadline = time.monotonic() + 10
        while not rising_after(backend.edges(), t_cmd + 0.06) and time.monotonic() < deadline:
            time.sleep(0.02)
    pkt = p.decode_packet(raw_exchange(box, b"V?", 10))
    assert pkt.value == 14
    if box.extensions:
        info = p.decode_packet(raw_exchange(box, b"I?", 10))
        assert info.count == box.icr1, "the truncated T= must not change ICR1"
    for _ in range(5):
        box.query()


def read_name_like_braid(box) -> tuple[bytes, bytes]:
    """The Braid host: write N?, wait 0.5 s, read up to 10 bytes; name = 8 bytes, the rest is CRC text."""
    with box._lock:
        box.port.write(b"N?")
        time.sleep(0.5)
        box.port.timeout = 0.05
        reply = box.port.read(10)
    assert len(reply) > 8, "No CRC returned"
    return reply[:8], reply[8:]


def test_conformance_replay_strawlab_host(backend):
    """Bytes the Straw Lab hosts send at start-up and in operation, and the replies they expect.

    Start-up (braid-triggerbox): N? read after 0.5 s, CRC text compared with format!("{:X}") -
    upper-case, no leading zero; then V? once a second until a version packet (value 14).
    Operation: T= lo hi key, S0, S1 (no replies); P qi with a wrapping key; O= a0 a1 'x' (reply
    read and ignored); N= name + two upper-case hex digits.
    """
    box = backend.box
    name, crc_text = read_name_like_braid(box)
    assert crc_text == f"{p.crc8_maxim(name):X}".encode()
    for _ in range(3):
        pkt = p.decode_packet(raw_exchange(box, b"V?", 10))
        assert (pkt.header, pkt.value) == ("V", 14)
    icr1 = round(16e6 / 8 / 100)               # their rate rule: ICR1 = round(base / rate), key '1'
    assert raw_exchange(box, b"T=" + bytes([icr1 & 0xFF, icr1 >> 8]) + b"1" + b"S0" + b"S1", 1, 0.15) == b""
    for qi in (0, 1, 2, 254, 255, 0):
        pkt = p.decode_packet(raw_exchange(box, b"P" + bytes([qi]), 10))
        assert (pkt.header, pkt.value) == ("P", qi)
    both = raw_exchange(box, b"P\x07P\x08", 20)     # two in flight: two well-formed packets
    assert [p.decode_packet(both[:10]).value, p.decode_packet(both[10:]).value] == [7, 8]
    pkt = p.decode_packet(raw_exchange(box, b"O=" + bytes([0x00, 0x08, 0xFF, 0x0F]) + b"x", 10))
    assert (pkt.header, pkt.value) == ("O", ord("x"))
    assert raw_exchange(box, b"ZZ", 1, 0.15) == b""          # unknown pairs are ignored
    for new_name in (b"rig4\0\0\0\0", name):     # N= then N? as their host does; rig4's CRC is 0x0A: one digit
        box.send(b"N=" + new_name + f"{p.crc8_maxim(new_name):02X}".encode())
        got, crc_text = read_name_like_braid(box)
        assert got == new_name and crc_text == f"{p.crc8_maxim(new_name):X}".encode()
    assert raw_exchange(box, b"S2", 1, 0.1) == b""


def test_name_roundtrip_with_crc(backend):
    box = backend.box
    old = box.get_name()
    box.set_name("rig-7")
    assert box.get_name() == "rig-7"
    box.set_name("rig4")                                     # CRC 0x0A: the reply has one hex digit
    assert box.get_name() == "rig4"
    box.set_name("rig-7")
    box.send(b"N=" + p.encode_name("bad") + b"00")           # wrong CRC: rejected
    assert box.get_name() == "rig-7"
    box.set_name(old[:8])


def test_analog_out_acknowledged(backend):
    backend.box.analog_out(1234, 4095)
    if backend.name == "python":
        assert backend.emulator.analog == (1234, 4095)
    with pytest.raises(ValueError, match="12-bit"):
        backend.box.analog_out(5000, 0)


def test_thread_safe_concurrent_queries(backend):
    box = backend.box
    errors, counts = [], []

    def worker():
        try:
            for _ in range(25):
                counts.append(box.query()[1])
        except Exception as exc:          # collected and asserted below
            errors.append(exc)
    threads = [threading.Thread(target=worker) for _ in range(3)]
    for t in threads:
        t.start()
    box.set_rate(250)
    for t in threads:
        t.join()
    assert not errors and len(counts) == 75


def test_unplug_then_reconnect_restores_rate(backend):
    if backend.name == "hardware":
        pytest.skip("hardware: unplugging needs a person")
    box = backend.box
    box.set_rate(100)
    box.start()
    backend.unplug()
    with pytest.raises(DeviceDisconnectedError):
        for _ in range(3):
            box.query()
            time.sleep(0.05)
    box.reconnect()
    assert box.version == 14 and box.rate_hz == 100.0
    time.sleep(0.05)
    info = p.decode_packet(raw_exchange(box, b"I?", 10))
    assert (info.count, info.tcnt) == (p.choose_timer(100)[1], 8)
    _, c1, _, _ = box.query()
    time.sleep(0.1)
    assert box.query()[1] > c1, "running again after the reconnect"


@pytest.fixture(params=["python", "simavr", "hardware"])
def realtime_backend(request, backend_factory):
    # half real time: the throttled harness then keeps pace on a loaded 2-core machine
    # (it needs ~45% of a core at full speed); the clock model is agnostic to the time base
    kw = {"realtime": True, "speed": 0.5} if request.param == "simavr" else {}
    return backend_factory(request.param, **kw)


def test_clock_model_converges(realtime_backend):
    backend = realtime_backend
    box = backend.box
    box.set_rate(250)
    box.synchronize()
    taken = 0
    # ~2.5 s of samples every 0.05 s; on a loaded machine more (up to 20 s): the model rightly drops samples
    # whose round trip was slow (a CI run at load 10 kept 9 of 50), so it is given more, not trusted on fewer
    while taken < 50 or (taken < 400 and not (box.clock.valid and box.clock.n_samples >= 10)):
        time.sleep(0.05)
        box.sample_clock()
        taken += 1
    clock = box.clock
    assert clock.valid and clock.n_samples >= 10
    assert clock.samples.shape == (taken, 4)
    assert clock.time_to_pulse(clock.pulse_to_time(100.0)) == pytest.approx(100.0)
    if not backend.observable:
        assert clock.gain == pytest.approx(1 / 250, rel=1e-3) and clock.residual < 2e-3
        return
    s0 = start_ref(backend, last_s0(backend))
    host = np.array([h for t, lv, h in backend.host_edges() if lv == 1 and t >= s0])
    idx = np.arange(len(host))
    # truth: when each pulse happened in host time. A throttled simavr on a loaded machine
    # may run a little slower than real time, so compare with the measured gain, not 1/250.
    true_gain, true_offset = np.polyfit(idx, host, 1)
    # ... and its speed varies while the machine's load does (seen: 2.5% between the model's window and
    # the whole run at a load of 4-7 on 2 cores); the prediction errors below are the real check there
    assert clock.gain == pytest.approx(true_gain, rel=5e-2 if backend.name == "simavr" else 2e-3)
    if backend.name == "python":
        assert clock.gain == pytest.approx(1 / 250, rel=5e-4)
    err = np.abs(clock.pulse_to_time(idx) - host)
    # the best any straight line can do: a throttled emulator on a busy machine jitters by itself
    jitter = np.abs(true_gain * idx + true_offset - host)
    print(f"\n{backend.name}: clock prediction error median {np.median(err) * 1e3:.3f} ms, "
          f"max {err.max() * 1e3:.3f} ms over {len(host)} pulses; fit rms {clock.residual * 1e3:.3f} ms; "
          f"emulator's own timing jitter median {np.median(jitter) * 1e3:.3f} ms")
    assert np.median(err) < np.median(jitter) + 1e-3
    assert clock.residual < 3 * np.sqrt(np.mean(jitter ** 2)) + 1e-3


def test_rate_change_while_running_has_no_long_gap(backend):
    """Lowering ICR1 below a running TCNT1 must not let the counter run on to 0xFFFF (a 33 ms gap)."""
    need_observable(backend)
    if backend.name == "simavr":
        pytest.skip("simavr applies a new ICR1 only when the timer is reconfigured (next S1), "
                    "unlike silicon, so a rate change while running cannot be judged there")
    box = backend.box
    box.set_rate(50)
    n0 = count_rx(backend)
    box.synchronize()
    s1 = start_ref(backend, last_rx(backend, b"S0", n0))
    for k in range(6):
        wait_count(box, box.query()[1] + 1)
        time.sleep(0.003 * k)
        box.set_rate(100)
        wait_count(box, box.query()[1] + 2)
        box.set_rate(50)
    wait_count(box, box.query()[1] + 2)
    box.stop()
    r = rising_after(backend.edges(), s1)
    assert len(r) > 20
    assert max(np.diff(r)) < 0.0201, "a period longer than the slower rate's"
