"""FaultyPort: wraps any port and corrupts the device -> host stream on request.

The behaviour suite uses it on every backend (Python emulator, simavr,
hardware) to show that injected garbage and truncated packets neither crash
nor desynchronise the host: bytes can be inserted before what the device
sends, or a stretch of the incoming stream dropped (a truncated packet).
"""
from __future__ import annotations

import threading


class FaultyPort:
    """Wraps any port and corrupts the device -> host stream on request (fault-injection tests)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self._insert = bytearray()
        self._drops: list[tuple[int, int]] = []
        self._flips: list[int] = []                 # stream positions whose byte is inverted
        self._corrupt_headers: list[int] = []       # packet headers whose next packet gets a bad checksum
        self._prev = -1
        self._pos = 0
        self._lock = threading.Lock()

    def insert(self, data: bytes) -> None:
        """The next read returns these bytes before anything the device sends."""
        with self._lock:
            self._insert += data

    def drop(self, after: int, n: int) -> None:
        """Lose n bytes of the incoming stream, starting ``after`` bytes from now (truncation)."""
        with self._lock:
            start = self._pos + after
            self._drops.append((start, start + n))

    def corrupt_packet(self, header: bytes, times: int = 1) -> None:
        """Give the next *times* packets with this header a bad checksum (a bit error on the line)."""
        with self._lock:
            self._corrupt_headers += [header[0]] * times

    def read(self, size: int = 1) -> bytes:
        out = bytearray()
        with self._lock:
            take = self._insert[:size]
            out += take
            del self._insert[:len(take)]
        while len(out) < size:
            chunk = self.inner.read(size - len(out))
            if not chunk:
                break
            with self._lock:
                for b in chunk:
                    if b == 0x07 and self._prev in self._corrupt_headers:   # header, length: checksum in 8
                        self._corrupt_headers.remove(self._prev)
                        self._flips.append(self._pos + 8)
                    self._prev = b
                    if self._pos in self._flips:
                        self._flips.remove(self._pos)
                        b ^= 0xFF
                    if not any(s <= self._pos < e for s, e in self._drops):
                        out.append(b)
                    self._pos += 1
                self._drops = [(s, e) for s, e in self._drops if e > self._pos]
        return bytes(out)

    def __getattr__(self, name):              # write, close, is_open... pass through
        return getattr(self.inner, name)

    @property
    def timeout(self):
        return self.inner.timeout

    @timeout.setter
    def timeout(self, value) -> None:
        self.inner.timeout = value

    @property
    def in_waiting(self) -> int:
        return len(self._insert) + self.inner.in_waiting

    def reset_input_buffer(self) -> None:
        with self._lock:
            self._insert.clear()
        self.inner.reset_input_buffer()
