"""Client paths that need no device-side observation: sim mode, the pty emulator, the Straw Lab
flavour (handshake window, no additions, first-pulse offset), listeners in real time, the CLI."""
from __future__ import annotations

import time

import numpy as np
import pytest

from labrig import cli
from labrig.errors import DeviceError, DeviceTimeoutError
from labrig.triggerbox.client import TriggerBox
from labrig.triggerbox.emulator import FirmwareEmulator
from labrig.triggerbox.ports import EmulatorPort, PtyEmulator, RealTimeRunner


def test_sim_listener_fires_in_real_time_at_250hz():
    with TriggerBox.open("sim", clock_interval=None) as box:
        assert box.emulator is not None
        box.set_rate(250)
        got = []
        box.emulator.add_pulse_listener(lambda i, t: got.append((i, t, time.monotonic())))
        box.pulses(100, wait=True)
        time.sleep(0.02)
    idx = [i for i, _, _ in got]
    assert idx == list(range(100))
    t = np.array([x for _, x, _ in got])
    assert np.allclose(np.diff(t), 0.004, atol=1e-9)
    lateness = np.array([c - x for _, x, c in got])
    assert np.median(lateness) < 0.003        # delivered promptly from the emulator thread


def test_clock_thread_samples_and_close_is_clean():
    box = TriggerBox.open("sim", clock_interval=0.02)
    box.set_rate(250)
    box.synchronize()
    box.wait_for_clock(n=10, timeout=5.0)
    assert box.clock.gain == pytest.approx(0.004, rel=1e-2)    # 10 samples over 0.2 s
    box.close()
    box.close()                                   # idempotent
    with pytest.raises(DeviceError):
        box.query()


def test_pty_emulator_opens_like_a_serial_port():
    with PtyEmulator() as pe:
        with TriggerBox.open(pe.path, boot_wait=0.0, clock_interval=None) as box:
            assert box.version == 14 and box.extensions == 1
            assert box.set_rate(100) == 100.0
            box.pulses(10, wait=True)
            assert box.query()[1] == 10


def strawlab_box(boot_delay=0.6, **kw):
    emu = FirmwareEmulator("strawlab", t0=time.monotonic(), boot_delay=boot_delay)
    runner = RealTimeRunner(emu)
    opts = {"poll_interval": 0.2, "handshake_timeout": 5.0, "clock_interval": None, **kw}
    return TriggerBox(EmulatorPort(runner), emulator=emu, on_close=runner.close, **opts)


def test_strawlab_firmware_handshake_window_and_first_pulse_offset():
    t0 = time.monotonic()
    with strawlab_box() as box:
        assert time.monotonic() - t0 >= 0.6      # no reply during the name-handshake window
        assert box.extensions == 0 and box.first_pulse_count == 1
        box.set_rate(100)
        box.pulses(5, wait=True, timeout=3.0)          # no X=: S1, then S2 from the host at pulse 5
        assert box.emulator.edge_index >= 5 and not box.emulator.running
        assert box.host_stop.final_count == box.query()[1] >= 5 + box.first_pulse_count
        box.set_rate(250)
        box.synchronize()
        time.sleep(0.05)
        box.stop()
        _, count, tcnt, _ = box.query()
        assert int(box.pulse_count_to_index(count, tcnt)) == box.emulator.edge_index - 1


def test_handshake_gives_up_with_a_clear_error():
    import threading
    before = threading.active_count()
    with pytest.raises(DeviceTimeoutError, match="no version reply"):
        strawlab_box(boot_delay=60.0, handshake_timeout=0.5)
    time.sleep(0.1)
    assert threading.active_count() <= before, "a failed open must not leave threads running"



def run_cli(capsys, *argv):
    rc = cli.main(["triggerbox", *argv])
    out = capsys.readouterr()
    return rc, out.out + out.err


def test_cli_against_sim_and_a_port(capsys):
    rc, out = run_cli(capsys, "info", "--port", "sim", "--samples", "3")
    assert rc == 0 and "protocol: 14" in out and "firmware: labrig" in out
    rc, out = run_cli(capsys, "rate", "250", "--port", "sim")
    assert rc == 0 and "set 250.000000 Hz" in out and "ICR1 7999" in out
    rc, out = run_cli(capsys, "rate", "0.5", "--port", "sim")
    assert rc == 2 and "outside the triggerbox range" in out
    rc, out = run_cli(capsys, "pulses", "20", "--rate", "500", "--port", "sim")
    assert rc == 0 and "firmware count 20" in out
    with PtyEmulator() as pe:
        for argv in (["start", "--reset"], ["stop"], ["pulses", "5"], ["info", "--samples", "2"]):
            rc, out = run_cli(capsys, *argv, "--port", pe.path, "--boot-wait", "0")
            assert rc == 0, out
    rc, out = run_cli(capsys, "info", "--port", "/dev/does-not-exist")
    assert rc == 2 and "does not exist" in out


def test_cli_against_the_real_firmware_in_simavr(capsys, simavr_build):
    from labrig.triggerbox.simavr import SimavrHarness
    elf, harness = simavr_build
    with SimavrHarness(elf, harness) as h:
        rc, out = run_cli(capsys, "info", "--port", h.path, "--boot-wait", "0", "--samples", "3")
        assert rc == 0 and "firmware: labrig" in out and "ICR1 10000" in out
        rc, out = run_cli(capsys, "pulses", "30", "--rate", "500", "--port", h.path, "--boot-wait", "0")
        assert rc == 0 and "firmware count 30" in out
        time.sleep(0.05)
        s0 = h.rx_commands(b"S0")[-1]
        later_s1 = [t for t in h.rx_commands(b"S1") if t > s0][0]
        assert sum(1 for t, lv in h.edges() if lv == 1 and t >= later_s1) == 30


def test_firmware_name_window_in_simavr(simavr_build):
    """The real firmware after reset: N? answered (arduino-udev window), then V? ends the window."""
    import serial

    from labrig.triggerbox import protocol as p
    from labrig.triggerbox.simavr import SimavrHarness
    elf, harness = simavr_build
    with SimavrHarness(elf, harness) as h:
        s = serial.Serial(h.path, 9600, timeout=2.0)          # arduino-udev talks 9600 in the window
        try:
            s.write(b"N?")
            reply = s.read(9)
            deadline = time.monotonic() + 1.0
            while time.monotonic() < deadline and s.in_waiting == 0:
                time.sleep(0.01)
            reply += s.read(s.in_waiting)
            assert reply[:8] == b"labrig\0\0"
            assert reply[8:] == f"{p.crc8_maxim(reply[:8]):X}".encode()
            s.baudrate = 115200          # a 115200 byte garbles at 9600 and ends the window: poll V? like hosts
            for _ in range(20):
                s.write(b"V?")
                s.timeout = 0.2
                got = s.read(10)
                if len(got) == 10:
                    break
            assert p.decode_packet(got).value == 14
        finally:
            s.close()
