"""Pure protocol maths: packets, framing with resync, rate choice, CRC, and firmware/host agreement."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from labrig.errors import ProtocolError
from labrig.triggerbox import protocol as p

FIRMWARE_C = Path(__file__).resolve().parents[2] / "firmware" / "triggerbox" / "triggerbox.c"


def test_packet_roundtrip_and_checksum():
    raw = p.encode_packet("P", 200, 0x01020304, 0xBEEF)
    assert len(raw) == 10 and raw[:2] == b"P\x07"
    assert raw[9] == sum(raw[2:9]) & 0xFF
    assert p.decode_packet(raw) == p.Packet("P", 200, 0x01020304, 0xBEEF)
    bad = bytearray(raw)
    bad[5] ^= 1
    with pytest.raises(ProtocolError, match="checksum"):
        p.decode_packet(bytes(bad))
    with pytest.raises(ProtocolError, match="10 bytes"):
        p.decode_packet(raw[:9])


def test_framer_resynchronises_after_garbage_and_truncation():
    a, b, c = (p.encode_packet(h, i, i * 1000, i) for h, i in (("V", 14), ("P", 3), ("O", 9)))
    rng = np.random.default_rng(0)
    stream = b"\x00P\x07\x01" + a + b[:4] + bytes(rng.integers(0, 256, 30, dtype=np.uint8)) + b + c
    fr = p.PacketFramer()
    got = []
    for i in range(0, len(stream), 7):              # arbitrary chunking
        got += fr.feed(stream[i:i + 7])
    assert [(x.header, x.value) for x in got][:1] == [("V", 14)]
    assert [(x.header, x.value) for x in got][-2:] == [("P", 3), ("O", 9)]
    assert fr.dropped > 0


def test_two_queued_packets_both_decode():
    """The Straw Lab hosts' whole-buffer checksum rejects this; per-packet framing must not."""
    fr = p.PacketFramer()
    got = fr.feed(p.encode_packet("P", 1, 5, 6) + p.encode_packet("P", 2, 7, 8))
    assert [x.value for x in got] == [1, 2]


@pytest.mark.parametrize("hz,prescaler,icr1", [(25, 64, 9999), (100, 8, 19999), (250, 8, 7999), (500, 8, 3999),
                                               (30.0, 64, 8332), (1000, 8, 1999)])
def test_rate_choice(hz, prescaler, icr1):
    pre, top, actual = p.choose_timer(hz)
    assert (pre, top) == (prescaler, icr1)
    assert top > p.OCR1A
    assert actual == 16e6 / (pre * (top + 1))


def test_rate_choice_is_best_over_all_settings():
    for hz in (3.9, 12.345, 31.0, 99.9, 249.3, 777.0):
        pre, top, actual = p.choose_timer(hz)
        tops = np.arange(p.MIN_ICR1, 65536)
        best = min(np.abs(16e6 / (q * (tops + 1)) - hz).min() for q in (8, 64))
        assert abs(actual - hz) == pytest.approx(best, abs=1e-12)


def test_rate_choice_rejects_impossible_rates():
    for bad in (0, -5, 2.0, 5000, float("nan")):
        with pytest.raises(ValueError):
            p.choose_timer(bad)


def test_crc8_maxim_check_value_and_name_command():
    assert p.crc8_maxim(b"123456789") == 0xA1            # the catalogued check value
    cmd = p.cmd_set_name("rig1")
    assert cmd[:2] == b"N=" and len(cmd) == 12
    crc = p.crc8_maxim(p.encode_name("rig1"))
    assert cmd[10:] == f"{crc:02X}".encode() and cmd[10:].upper() == cmd[10:]
    assert p.decode_name(p.encode_name("rig1"), cmd[10:]) == "rig1"
    with pytest.raises(ProtocolError):
        p.decode_name(p.encode_name("rig1"), b"00" if crc else b"01")
    with pytest.raises(ValueError):
        p.encode_name("much-too-long")


def test_pulse_phase_is_continuous_across_the_falling_edge():
    icr1 = 7999
    # count k while high (tcnt <= 1000), k + 1 after the fall: the phase must not jump
    assert p.pulse_phase(5, 1000, icr1) == pytest.approx(5 + 1000 / 8000)
    assert p.pulse_phase(6, 1001, icr1) == pytest.approx(5 + 1001 / 8000)
    assert p.pulse_phase(6, 7999, icr1) < p.pulse_phase(6, 0, icr1) + 1


def test_firmware_constants_agree_with_host():
    src = FIRMWARE_C.read_text()

    def define(name):
        m = re.search(rf"#define {name} (\S+)", src)
        assert m, f"{name} missing from {FIRMWARE_C.name}"
        return int(m.group(1), 0) if not m.group(1).startswith("'") else ord(m.group(1)[1])
    assert define("PROTOCOL_VERSION") == p.PROTOCOL_VERSION
    assert define("LABRIG_EXTENSION") == p.LABRIG_EXTENSION
    assert define("PACKET_PAYLOAD") == p.PAYLOAD_LEN
    assert define("TRIGGER_OCR1A") == p.OCR1A
    assert define("BOOT_ICR1") == p.BOOT_ICR1
    assert define("KEY_DIV8") == p.PRESCALERS[8] and define("KEY_DIV64") == p.PRESCALERS[64]
    assert define("TCCR1A_PWM") == 0xAA and define("TCCR1B_DIV8") == 0x1A and define("TCCR1B_DIV64") == 0x1B
    assert define("NAME_LEN") == p.NAME_LEN


def test_command_encoders_validate():
    assert p.cmd_timer(7999, 8) == b"T=" + bytes([7999 & 0xFF, 7999 >> 8]) + b"1"
    assert p.cmd_stop_after(1000, 7) == b"X=\xe8\x03\x00\x00\x07"
    with pytest.raises(ValueError):
        p.cmd_timer(7999, 16)
    with pytest.raises(ValueError):
        p.cmd_query(256)
    with pytest.raises(ValueError):
        p.cmd_analog(4096, 0, 1)
