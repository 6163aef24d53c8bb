"""The triggerbox wire protocol (Straw Lab protocol 14 plus labrig additions), written down once.

Pure encode/decode: no I/O, no clocks. The firmware (firmware/triggerbox/
triggerbox.c), the Python emulator and the host client all follow these
constants; tests/triggerbox/test_protocol_constants.py checks that the C
source agrees with them.

Facts (see shared/reference/triggerbox-protocol.md):
- host -> device: 2-byte commands ``cmd, value``; ``T=`` and ``O=`` and
  ``N=`` carry extra bytes; unknown pairs are ignored.
- device -> host: 10-byte packets ``header, 0x07, value, u32 count (LE),
  u16 TCNT1 (LE), checksum`` where checksum = sum of the 7 payload bytes & 0xFF.
- labrig additions (never sent by protocol-14 hosts, ignored by the Straw Lab
  firmware): ``I?`` (capabilities packet 'I') and ``X=`` n0 n1 n2 n3 key
  (stop after the pulse count reaches n; packet 'X' echoes key).

Unlike the Straw Lab hosts, which checksum their whole receive buffer, the
:class:`PacketFramer` frames packet by packet and resynchronises after garbage.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from labrig.errors import ProtocolError

BAUD = 115200
BYTE_TIME_S = 10.0 / BAUD           # 8N1: start + 8 data + stop bits
F_CPU = 16_000_000
PROTOCOL_VERSION = 14
LABRIG_EXTENSION = 1                # value of the 'I' packet
PACKET_LEN = 10
PAYLOAD_LEN = 7
OCR1A = 1000                        # trigger high from BOTTOM to OCR1A (1001 ticks)
MIN_ICR1 = OCR1A + 1                # ICR1 must exceed OCR1A or no pulse appears on D9
MAX_ICR1 = 0xFFFF
PRESCALERS = {8: ord("1"), 64: ord("2")}    # prescaler -> T= key byte
KEY_TO_PRESCALER = {v: k for k, v in PRESCALERS.items()}
BOOT_PRESCALER = 64
BOOT_ICR1 = 10000
NAME_LEN = 8
HEADERS = frozenset(b"PVOIX")

CMD_VERSION = b"V?"
CMD_STOP_RESET = b"S0"
CMD_START = b"S1"
CMD_PAUSE = b"S2"
CMD_NAME_QUERY = b"N?"
CMD_INFO = b"I?"


@dataclass(frozen=True)
class Packet:
    """One decoded device -> host packet."""
    header: str      # 'P', 'V', 'O', 'I' or 'X'
    value: int       # u8: version, echoed key or seq
    count: int       # u32 pulse count latched with tcnt
    tcnt: int        # u16 TCNT1


def checksum(payload: bytes) -> int:
    return sum(payload) & 0xFF


def encode_packet(header: str, value: int, count: int, tcnt: int) -> bytes:
    """Build a 10-byte packet (used by the emulator and by tests)."""
    if len(header) != 1 or ord(header) not in HEADERS:
        raise ProtocolError(f"unknown packet header {header!r}")
    payload = struct.pack("<BIH", value & 0xFF, count & 0xFFFFFFFF, tcnt & 0xFFFF)
    return bytes([ord(header), PAYLOAD_LEN]) + payload + bytes([checksum(payload)])


def decode_packet(data: bytes) -> Packet:
    """Decode exactly one 10-byte packet; ProtocolError when it is not one."""
    if len(data) != PACKET_LEN:
        raise ProtocolError(f"packet must be {PACKET_LEN} bytes, got {len(data)}")
    if data[0] not in HEADERS or data[1] != PAYLOAD_LEN:
        raise ProtocolError(f"bad packet start {data[:2]!r}")
    payload = data[2:9]
    if checksum(payload) != data[9]:
        raise ProtocolError(f"bad checksum {data[9]:#04x} (expected {checksum(payload):#04x})")
    value, count, tcnt = struct.unpack("<BIH", payload)
    return Packet(chr(data[0]), value, count, tcnt)


class PacketFramer:
    """Incremental per-packet framing with resynchronisation.

    Feed raw bytes; take complete, checksum-valid packets. A byte that cannot
    start a valid packet is dropped (counted in ``dropped``), so garbage or a
    truncated packet costs at most the bytes involved, never the stream.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.dropped = 0

    def feed(self, data: bytes) -> list[Packet]:
        self._buf.extend(data)
        out: list[Packet] = []
        while True:
            start = self._find_start()
            if start < 0 or len(self._buf) - start < PACKET_LEN:
                break
            try:
                out.append(decode_packet(bytes(self._buf[start:start + PACKET_LEN])))
            except ProtocolError:
                del self._buf[:start + 1]
                self.dropped += start + 1
                continue
            del self._buf[:start + PACKET_LEN]
            self.dropped += start
        return out

    def _find_start(self) -> int:
        buf = self._buf
        for i, b in enumerate(buf):
            if b in HEADERS and (i + 1 >= len(buf) or buf[i + 1] == PAYLOAD_LEN):
                return i
        self.dropped += len(buf)
        buf.clear()
        return -1

    @property
    def pending(self) -> int:
        return len(self._buf)

    def clear(self) -> None:
        self._buf.clear()


# ---- host -> device commands -------------------------------------------------

def _u8(name: str, v: int) -> int:
    if not isinstance(v, int) or not 0 <= v <= 255:
        raise ValueError(f"{name} must be an int in 0..255, got {v!r}")
    return v


def cmd_query(qi: int) -> bytes:
    return b"P" + bytes([_u8("query key", qi)])


def cmd_timer(icr1: int, prescaler: int) -> bytes:
    if prescaler not in PRESCALERS:
        raise ValueError(f"prescaler must be one of {sorted(PRESCALERS)}, got {prescaler!r}")
    if not isinstance(icr1, int) or not 0 < icr1 <= MAX_ICR1:
        raise ValueError(f"ICR1 must be an int in 1..{MAX_ICR1}, got {icr1!r}")
    return b"T=" + struct.pack("<H", icr1) + bytes([PRESCALERS[prescaler]])


def cmd_analog(a0: int, a1: int, seq: int) -> bytes:
    for name, v in (("channel 0", a0), ("channel 1", a1)):
        if not isinstance(v, int) or not 0 <= v <= 4095:
            raise ValueError(f"analog {name} must be a 12-bit int 0..4095, got {v!r}")
    return b"O=" + struct.pack("<HH", a0, a1) + bytes([_u8("seq", seq)])


def cmd_stop_after(n: int, key: int) -> bytes:
    """labrig addition: stop the timer when the pulse count reaches n (0 = no limit)."""
    if not isinstance(n, int) or not 0 <= n <= 0xFFFFFFFF:
        raise ValueError(f"pulse limit must be an int in 0..2**32-1, got {n!r}")
    return b"X=" + struct.pack("<I", n) + bytes([_u8("key", key)])


def crc8_maxim(data: bytes) -> int:
    """CRC-8/MAXIM (Dallas 1-Wire): reflected polynomial 0x8C, init 0."""
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8C if crc & 1 else crc >> 1
    return crc


def encode_name(name: str | bytes) -> bytes:
    raw = name.encode("ascii") if isinstance(name, str) else bytes(name)
    if len(raw) > NAME_LEN:
        raise ValueError(f"device name must be at most {NAME_LEN} ASCII bytes, got {len(raw)}")
    return raw.ljust(NAME_LEN, b"\0")


def cmd_set_name(name: str | bytes) -> bytes:
    """``N=`` name[8] + CRC-8 as two upper-case hex digits (always two: see the host bug)."""
    raw = encode_name(name)
    return b"N=" + raw + f"{crc8_maxim(raw):02X}".encode()


def decode_name(raw: bytes, crc_text: bytes) -> str:
    if len(raw) != NAME_LEN:
        raise ProtocolError(f"name reply must have {NAME_LEN} bytes, got {len(raw)}")
    try:
        crc = int(crc_text.decode("ascii"), 16)
    except (UnicodeDecodeError, ValueError) as exc:
        raise ProtocolError(f"name CRC is not hex text: {crc_text!r}") from exc
    if crc != crc8_maxim(raw):
        raise ProtocolError(f"name CRC mismatch: got {crc:02X}, expected {crc8_maxim(raw):02X}")
    return raw.rstrip(b"\0\xff").decode("ascii", errors="replace")


# ---- timer maths ------------------------------------------------------------

def rate_of(prescaler: int, icr1: int) -> float:
    """The rate actually produced: the period is ICR1 + 1 ticks."""
    return F_CPU / (prescaler * (icr1 + 1))


def choose_timer(rate_hz: float) -> tuple[int, int, float]:
    """Pick (prescaler, ICR1, actual_hz) with the smallest rate error.

    ICR1 must exceed OCR1A (else no pulse on D9); on ties the finer prescaler
    (/8) wins. Raises ValueError when no setting can produce the rate.
    """
    if not isinstance(rate_hz, (int, float)) or not rate_hz > 0 or rate_hz != rate_hz:
        raise ValueError(f"rate must be a positive number of Hz, got {rate_hz!r}")
    best = None
    for prescaler in sorted(PRESCALERS):          # /8 first: wins ties
        exact = F_CPU / (prescaler * rate_hz) - 1
        for icr1 in {int(exact), int(exact) + 1}:
            if not MIN_ICR1 <= icr1 <= MAX_ICR1:
                continue
            err = abs(rate_of(prescaler, icr1) - rate_hz)
            if best is None or err < best[0]:
                best = (err, prescaler, icr1)
    if best is None:
        lo, hi = rate_of(64, MAX_ICR1), rate_of(8, MIN_ICR1)
        raise ValueError(f"rate {rate_hz} Hz is outside the triggerbox range {lo:.3f}..{hi:.1f} Hz")
    _, prescaler, icr1 = best
    return prescaler, icr1, rate_of(prescaler, icr1)


def pulse_phase(count: int, tcnt: int, icr1: int, ocr1a: int = OCR1A) -> float:
    """Fractional pulse number from a latched (count, TCNT1).

    The count increments at the falling edge (TCNT1 passes OCR1A), so while
    the pulse is high (tcnt <= OCR1A) the count of the current pulse is not
    yet in. Subtracting one once tcnt > OCR1A makes the stamp continuous:
    phase == k exactly at the rising edge of the pulse whose falling edge
    makes the count k + 1.
    """
    return count + tcnt / (icr1 + 1) - (1 if tcnt > ocr1a else 0)
