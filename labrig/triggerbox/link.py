"""Link: one conversation with a triggerbox over a port - framing, transactions, error mapping.

Split from the client so the driver reads as commands: every request/response
runs under one re-entrant lock (the clock thread's ``P`` queries interleave
with user commands); replies are framed per packet with resynchronisation
(:class:`protocol.PacketFramer`) and matched by header and key, so stale or
foreign packets are skipped; pyserial's SerialException/OSError become
DeviceDisconnectedError (an unplug), a missing reply DeviceTimeoutError.
"""
from __future__ import annotations

import threading
import time

import serial

from labrig.errors import DeviceDisconnectedError, DeviceError, DeviceTimeoutError
from labrig.protocols import SerialPort
from labrig.triggerbox import protocol as p


class Link:
    def __init__(self, port: SerialPort, *, timeout: float, retries: int) -> None:
        self.port, self.timeout, self.retries = port, float(timeout), int(retries)
        self.lock = threading.RLock()
        self.framer = p.PacketFramer()
        self._pending: list[p.Packet] = []
        self.stale_packets = 0
        self.connected = False      # set once a version reply arrived
        self.closed = False

    def replace(self, port) -> None:
        """Use a newly opened port (after reconnecting); buffered bytes are dropped."""
        with self.lock:
            self.port = port
            self.framer.clear()
            self._pending = []

    def io(self, fn, *args):
        try:
            return fn(*args)
        except (serial.SerialException, OSError) as exc:
            self.connected = False
            raise DeviceDisconnectedError(f"triggerbox disconnected: {exc}") from exc

    def write(self, data: bytes, *, connecting: bool = False) -> None:
        with self.lock:
            if self.closed:
                raise DeviceError("triggerbox is closed")
            if not self.connected and not connecting:
                raise DeviceDisconnectedError("triggerbox is disconnected; call reconnect()")
            self.io(self.port.write, data)

    def transact(self, cmd: bytes, header: str, value: int | None, *, timeout: float | None = None,
                 retries: int | None = None, connecting: bool = False, resend=None) -> p.Packet:
        """Send ``cmd`` and wait for the packet (header, value); value None matches any.

        On a timeout the command is sent again (``resend()`` may give a fresh
        (cmd, value)), ``retries`` times, then DeviceTimeoutError.
        """
        timeout = self.timeout if timeout is None else timeout
        retries = self.retries if retries is None else retries
        with self.lock:
            for attempt in range(retries + 1):
                if attempt and resend is not None:
                    cmd, value = resend()
                self.write(cmd, connecting=connecting)
                pkt = self._await(header, value, timeout)
                if pkt is not None:
                    return pkt
            raise DeviceTimeoutError(f"no {header!r} reply to {cmd[:2]!r} within {timeout:.3f} s "
                                     f"({retries + 1} attempt(s))")

    def _await(self, header: str, value: int | None, timeout: float) -> p.Packet | None:
        deadline = time.monotonic() + timeout
        while True:
            while self._pending:
                pkt = self._pending.pop(0)
                if pkt.header == header and (value is None or pkt.value == value):
                    return pkt
                self.stale_packets += 1
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            self.port.timeout = min(remaining, 0.05)
            n = max(1, self.io(lambda: self.port.in_waiting))
            data = self.io(self.port.read, n)
            if data:
                self._pending.extend(self.framer.feed(data))

    def read_exact(self, n: int, timeout: float | None = None, allow_short: bool = False) -> bytes:
        """Raw bytes (for the N? reply, which is not a packet)."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        buf = bytearray()
        with self.lock:
            while len(buf) < n and time.monotonic() < deadline:
                self.port.timeout = max(0.001, min(deadline - time.monotonic(), 0.05))
                buf += self.io(self.port.read, n - len(buf))
        if len(buf) < n and not allow_short:
            raise DeviceTimeoutError(f"expected {n} bytes from the triggerbox, got {len(buf)}")
        return bytes(buf)

    def close(self) -> None:
        with self.lock:
            self.closed = True
            self.port.close()
