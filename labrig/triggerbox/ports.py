"""Ports a TriggerBox can have: the emulator in process, behind a pty, a real serial port, a faulty wrapper.

All follow the small pyserial subset the client uses: ``read(n)``,
``write(b)``, ``in_waiting``, ``timeout``, ``reset_input_buffer()``,
``close()``. Unplugging is modelled by raising ``serial.SerialException``
exactly as pyserial does, so the client's disconnect path is the real one.

:class:`RealTimeRunner` drives a :class:`FirmwareEmulator` from a clock
(``time.monotonic`` by default) in its own thread, so pulse listeners fire at
the pulse times - the simulated cameras take one frame per call.
"""
from __future__ import annotations

import heapq
import os
import select
import threading
import time
import tty
from typing import Callable

import serial

from labrig.errors import DeviceError
from labrig.triggerbox import protocol as p
from labrig.triggerbox.emulator import FirmwareEmulator
from labrig.triggerbox.faults import FaultyPort  # noqa: F401  (re-exported: ports are all here)

Clock = Callable[[], float]


class RealTimeRunner:
    """Runs an emulator in real time: delivers input at its due time, fires listeners at pulse times."""

    def __init__(self, emulator: FirmwareEmulator, clock: Clock = time.monotonic, max_sleep: float = 0.05) -> None:
        self.emulator, self.clock, self.max_sleep = emulator, clock, max_sleep
        emulator.auto_notify = False
        self._lock = threading.RLock()
        self._wake = threading.Condition(self._lock)
        self._inputs: list[tuple[float, int, bytes, Callable[[bytes, float], None]]] = []
        self._seq = 0
        self._stop = False
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="triggerbox-emulator", daemon=True)
        self._thread.start()

    def submit(self, data: bytes, due: float, reply: Callable[[bytes, float], None], baud: int | None = None) -> None:
        """Deliver ``data`` (sent at ``baud``) to the firmware at ``due``; ``reply(bytes, t)`` gets its answer."""
        with self._wake:
            heapq.heappush(self._inputs, (due, self._seq, bytes(data), reply, baud))
            self._seq += 1
            self._wake.notify()

    def reset(self) -> None:
        """DTR reset: the firmware reboots now; queued input is lost."""
        with self._wake:
            self._inputs.clear()
            self.emulator.reset(self.clock())
            self._wake.notify()

    def call(self, fn: Callable[[FirmwareEmulator, float], object]):
        """Run fn(emulator, now) under the emulator lock (for tests and tools)."""
        with self._lock:
            return fn(self.emulator, self.clock())

    def _run(self) -> None:
        try:
            while True:
                with self._wake:
                    if self._stop:
                        return
                    now = self.clock()
                    replies = []
                    while self._inputs and self._inputs[0][0] <= now:
                        due, _, data, reply, baud = heapq.heappop(self._inputs)
                        out = self.emulator.handle(data, due, baud=baud)
                        if out:
                            replies.append((reply, out, due))
                    self.emulator.advance(now)
                    nxt = [x for x in (self.emulator.next_event_time(),
                                       self._inputs[0][0] if self._inputs else None) if x is not None]
                for reply, out, due in replies:
                    reply(out, due)
                self.emulator.flush_listeners()      # outside the lock: listeners may call back
                with self._wake:
                    if self._stop:
                        return
                    delay = min([self.max_sleep] + [x - self.clock() for x in nxt])
                    if delay > 0 and not (self._inputs and self._inputs[0][0] <= self.clock()):
                        self._wake.wait(delay)
        except BaseException as exc:          # surfaced by EmulatorPort and close()
            self.error = exc

    def close(self) -> None:
        with self._wake:
            self._stop = True
            self._wake.notify()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()


class EmulatorPort:
    """In-process pyserial-like port wired to a RealTimeRunner.

    Models the line: a write reaches the firmware after ``len * byte_time +
    latency``; a reply becomes readable ``len * byte_time + latency`` after
    the firmware sent it (the asymmetry the clock model corrects).
    """

    def __init__(self, runner: RealTimeRunner, *, timeout: float | None = 1.0,
                 byte_time: float = p.BYTE_TIME_S, latency: float = 100e-6) -> None:
        self.runner, self.timeout = runner, timeout
        self.byte_time, self.latency = byte_time, latency
        self.baudrate = p.BAUD              # the host's line rate (9600 for the arduino-udev name window)
        self._rx: list[tuple[float, bytes]] = []
        self._ready = bytearray()
        self._cond = threading.Condition()
        self._open, self._unplugged = True, False
        self.is_open = True
        self._tx_free = self._rx_free = 0.0     # the line is FIFO: a byte waits for the previous one

    # -- faults --
    def unplug(self) -> None:
        """Simulate pulling the USB cable: every later call raises SerialException."""
        with self._cond:
            self._unplugged = True
            self._cond.notify_all()

    def inject(self, data: bytes) -> None:
        """Put bytes on the device -> host line now (garbage tests)."""
        self._on_reply(bytes(data), self.runner.clock() - self.byte_time * len(data))

    # -- pyserial subset --
    def _check(self) -> None:
        if self._unplugged:
            raise serial.SerialException("device reports readiness to read but returned no data "
                                         "(device disconnected or multiple access on port?)")
        if not self._open:
            raise serial.PortNotOpenError()
        if self.runner.error is not None:
            raise serial.SerialException(f"emulator failed: {self.runner.error!r}")

    def _on_reply(self, data: bytes, t: float) -> None:
        with self._cond:
            self._rx_free = max(t, self._rx_free) + len(data) * self.byte_time
            self._rx.append((self._rx_free + self.latency, data))
            self._cond.notify_all()

    def write(self, data: bytes) -> int:
        self._check()
        with self._cond:
            self._tx_free = max(self.runner.clock(), self._tx_free) + len(data) * self.byte_time
            due = self._tx_free + self.latency
        self.runner.submit(bytes(data), due, self._on_reply, baud=self.baudrate)
        return len(data)

    def _collect(self, now: float) -> None:
        while self._rx and self._rx[0][0] <= now:
            self._ready += self._rx.pop(0)[1]

    def read(self, size: int = 1) -> bytes:
        deadline = None if self.timeout is None else time.monotonic() + self.timeout
        with self._cond:
            while True:
                self._check()
                self._collect(self.runner.clock())
                remaining = None if deadline is None else deadline - time.monotonic()
                if len(self._ready) >= size or (remaining is not None and remaining <= 0):
                    out = bytes(self._ready[:size])
                    del self._ready[:size]
                    return out
                waits = [0.05] + ([remaining] if remaining is not None else [])
                if self._rx:
                    waits.append(self._rx[0][0] - self.runner.clock())
                self._cond.wait(max(min(waits), 1e-4))

    @property
    def in_waiting(self) -> int:
        with self._cond:
            self._check()
            self._collect(self.runner.clock())
            return len(self._ready)

    def reset_input_buffer(self) -> None:
        with self._cond:
            self._check()
            self._collect(self.runner.clock())
            self._ready.clear()

    def flush(self) -> None:
        self._check()

    def close(self) -> None:
        self._open = self.is_open = False


class PtyEmulator:
    """The Python emulator behind a pseudo-terminal: ``path`` opens like a real serial port."""

    def __init__(self, emulator: FirmwareEmulator | None = None, clock: Clock = time.monotonic) -> None:
        self.emulator = emulator or FirmwareEmulator(t0=clock())
        self.runner = RealTimeRunner(self.emulator, clock)
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        tty.setraw(self._master)
        self.path = os.ttyname(self._slave)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._pump, name="triggerbox-pty", daemon=True)
        self._thread.start()

    def _reply(self, data: bytes, t: float) -> None:
        try:
            os.write(self._master, data)
        except OSError:
            pass                              # nobody is reading the pty any more

    def _pump(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], 0.05)
            if not ready:
                continue
            try:
                data = os.read(self._master, 4096)
            except OSError:
                return
            self.runner.submit(data, self.runner.clock(), self._reply)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.runner.close()
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> "PtyEmulator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_serial(path: str, timeout: float = 0.5):
    """Open a real (or pty) serial port at 115200 8N1; clear errors for the usual Linux problems."""
    from labrig.errors import DeviceNotFoundError
    if not os.path.exists(path):
        raise DeviceNotFoundError(f"serial port {path} does not exist (is the triggerbox plugged in?)")
    try:
        return serial.Serial(path, p.BAUD, timeout=timeout, write_timeout=timeout)
    except serial.SerialException as exc:
        hint = ""
        if "ermission" in str(exc):
            hint = " (add yourself to the dialout group: sudo usermod -aG dialout $USER, then log in again)"
        elif "busy" in str(exc).lower():
            hint = " (another program, often ModemManager, holds the port)"
        raise DeviceError(f"cannot open serial port {path}: {exc}{hint}") from exc
