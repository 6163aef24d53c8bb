"""TriggerBox: the host driver. It *has* a port (real serial, pty, or the in-process emulator).

Every request/response is one transaction under one lock (thread-safe: the
clock thread's ``P`` queries interleave with user commands). Replies are
framed per packet with resynchronisation (:class:`protocol.PacketFramer`);
stale or foreign packets are skipped by header and key. Idempotent queries
are retried after a timeout, so a truncated or garbled reply costs one retry.

Hardware surprises handled here:
- opening the port resets an Uno (DTR): wait ``boot_wait`` then poll ``V?``
  every ``poll_interval`` until a version reply or ``handshake_timeout``
  (the Straw Lab firmware spends ~5 s in its 9600-baud name handshake first);
- the Straw Lab firmware lacks the labrig additions: ``I?`` gets no reply
  (asked again when a garbled reply came back, so one bad checksum does not
  make a labrig box look like a Straw Lab one); then ``pulses(n)`` starts
  with ``S1`` and a host thread sends ``S2`` once the count reaches n
  (extra pulses are possible and reported), and the first electrical pulse
  is assumed to be count phase 1 (override with ``first_pulse_count=``);
- a SerialException/OSError means the device went away:
  DeviceDisconnectedError, then ``reconnect()`` reopens and restores the rate.
"""
from __future__ import annotations

import logging
import itertools
import threading
import time
from typing import Callable

from labrig.errors import DeviceDisconnectedError, DeviceError, DeviceTimeoutError, ProtocolError
from labrig.triggerbox import hoststop
from labrig.triggerbox import protocol as p
from labrig.triggerbox.clock import ClockModel
from labrig.triggerbox.link import Link

logger = logging.getLogger(__name__)

STRAWLAB_FIRST_PULSE = 1    # phase of the first electrical pulse on the Straw Lab firmware (see README)


class TriggerBox:
    """Driver for a protocol-14 triggerbox (labrig or Straw Lab firmware)."""

    def __init__(self, port, *, port_factory: Callable[[], object] | None = None, emulator=None,
                 clock: Callable[[], float] = time.monotonic, timeout: float = 0.5, retries: int = 2,
                 boot_wait: float = 0.0, poll_interval: float = 1.0, handshake_timeout: float = 20.0,
                 clock_interval: float | None = 1.0, rtt_limit: float = 0.010,
                 first_pulse_count: float | None = None, byte_time: float = p.BYTE_TIME_S,
                 on_close: Callable[[], None] | None = None, use_extensions: bool = True) -> None:
        self._link = Link(port, timeout=timeout, retries=retries)
        self._factory, self.emulator = port_factory, emulator
        self._now, self.timeout = clock, float(timeout)
        self.boot_wait, self.poll_interval = float(boot_wait), float(poll_interval)
        self.handshake_timeout = float(handshake_timeout)
        self._keys = itertools.cycle(range(256))
        self._on_close = on_close
        self.version: int | None = None
        self.extensions = 0
        self.prescaler, self.icr1 = p.BOOT_PRESCALER, p.BOOT_ICR1
        self.running = True            # both firmwares boot running at 25 Hz
        self.last_error: BaseException | None = None
        self._first_override = first_pulse_count
        self.host_stop: hoststop.HostStop | None = None
        self.use_extensions = bool(use_extensions)   # False: drive any box as a Straw Lab v14 one
        self.clock = ClockModel(icr1=self.icr1, rtt_limit=rtt_limit, byte_time=byte_time)
        try:
            self._handshake()
        except BaseException:
            try:                          # release the port (and the emulator thread) we were given
                self._link.close()
            finally:
                if self._on_close:
                    self._on_close()
            raise
        self._clock_interval = clock_interval
        self._clock_stop = threading.Event()
        self._clock_thread: threading.Thread | None = None
        if clock_interval:
            self._clock_thread = threading.Thread(target=self._clock_loop, name="triggerbox-clock", daemon=True)
            self._clock_thread.start()

    # ---- opening -------------------------------------------------------------
    @classmethod
    def open(cls, port: str | None = None, **kw) -> "TriggerBox":
        """Open ``"sim"`` (the Python emulator in real time), a port path, or None (find the box)."""
        from labrig.triggerbox import discovery, ports
        from labrig.triggerbox.emulator import FirmwareEmulator
        if port == "sim":
            clock = kw.get("clock", time.monotonic)
            emu_kw = {k: kw.pop(k) for k in ("boot_delay", "name_window") if k in kw}
            emu = FirmwareEmulator(t0=clock(), flavor=kw.pop("flavor", "labrig"), **emu_kw)
            runner = ports.RealTimeRunner(emu, clock)

            def reopen():                     # like a Uno: opening the port resets the firmware
                runner.reset()
                return ports.EmulatorPort(runner, timeout=kw.get("timeout", 0.5))
            return cls(ports.EmulatorPort(runner, timeout=kw.get("timeout", 0.5)), emulator=emu,
                       port_factory=reopen, on_close=runner.close, **kw)
        path = port or discovery.find_port()
        timeout = kw.get("timeout", 0.5)
        kw.setdefault("boot_wait", 2.0)           # Uno resets on open: bootloader ~1-2 s
        return cls(ports.open_serial(path, timeout), port_factory=lambda: ports.open_serial(path, timeout), **kw)

    def __enter__(self) -> "TriggerBox":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def port(self):
        return self._link.port

    @property
    def first_pulse_count(self) -> float:
        """Count phase (protocol.pulse_phase) of labrig pulse 0, the first electrical pulse after S0."""
        return self.clock.first_pulse_phase

    def pulse_count_to_index(self, count: int, tcnt: int | None = None) -> float:
        """labrig pulse index from a firmware (count, TCNT1); without tcnt: the pulse whose fall made ``count``."""
        phase = count - 1 if tcnt is None else p.pulse_phase(count, tcnt, self.icr1)
        return phase - self.first_pulse_count

    def _handshake(self) -> None:
        if self.boot_wait > 0:
            time.sleep(self.boot_wait)
        deadline = time.monotonic() + self.handshake_timeout
        last: Exception | None = None
        while True:
            try:
                pkt = self._transact(p.CMD_VERSION, "V", None, timeout=min(self.poll_interval, self.timeout * 2),
                                     retries=0, connecting=True)
                break
            except DeviceTimeoutError as exc:
                last = exc
                if time.monotonic() >= deadline:
                    raise DeviceTimeoutError(f"no version reply within {self.handshake_timeout:.1f} s: is this "
                                             "a triggerbox at 115200 baud?") from last
                time.sleep(max(0.0, self.poll_interval - self.timeout * 2))
        if pkt.value != p.PROTOCOL_VERSION:
            raise ProtocolError(f"triggerbox firmware speaks protocol {pkt.value}, labrig needs {p.PROTOCOL_VERSION}")
        self.version = pkt.value
        self._link.connected = True
        info = self._query_info() if self.use_extensions else None
        if info is None:
            self.extensions = 0                       # Straw Lab firmware: ignores I?
        else:
            self.extensions, self.icr1, self.prescaler = info.value, info.count, info.tcnt
        default_first = 0 if self.extensions else STRAWLAB_FIRST_PULSE
        self.clock.first_pulse_phase = float(default_first if self._first_override is None else self._first_override)
        self.clock.reset(self.icr1)
        logger.info("triggerbox connected: protocol %s, %s firmware", self.version,
                    "labrig" if self.extensions else "Straw Lab")

    def _query_info(self, attempts: int = 4) -> p.Packet | None:
        """The 'I' capabilities packet, or None when the firmware stays silent (Straw Lab v14).

        Asked again after a garbled reply (bytes that failed the checksum) and
        once after silence, so a single bad packet never decides the firmware.
        """
        silent = 0
        for _ in range(attempts):
            dropped = self._framer.dropped + self._framer.pending
            try:
                return self._transact(p.CMD_INFO, "I", None, timeout=min(self.timeout, 0.3), retries=0)
            except DeviceTimeoutError:
                if self._framer.dropped + self._framer.pending == dropped:
                    silent += 1
                    if silent >= 2:
                        return None
        return None

    # ---- link ------------------------------------------------------------------
    @property
    def _lock(self):
        return self._link.lock

    @property
    def _framer(self):
        return self._link.framer

    @property
    def connected(self) -> bool:
        return self._link.connected

    @property
    def stale_packets(self) -> int:
        return self._link.stale_packets

    def _write(self, data: bytes) -> None:
        self._link.write(data)

    def _transact(self, *args, **kw) -> p.Packet:
        return self._link.transact(*args, **kw)

    def send(self, data: bytes) -> None:
        """Send a command that has no reply."""
        self._link.write(data)

    # ---- commands ----------------------------------------------------------------
    def query(self) -> tuple[float, int, int, float]:
        """One ``P`` query: (send_t, count, tcnt, recv_t) in host time."""
        with self._lock:
            box = {}

            def fresh():
                box["qi"] = next(self._keys)
                box["send"] = self._now()
                return p.cmd_query(box["qi"]), box["qi"]
            cmd, qi = fresh()
            pkt = self._transact(cmd, "P", qi, resend=fresh)
            return box["send"], pkt.count, pkt.tcnt, self._now()

    def sample_clock(self) -> bool:
        """Take one clock sample now and feed the model; True when it passed the rtt filter."""
        with self._lock:
            send, count, tcnt, recv = self.query()
            return self.clock.add_sample(send, count, tcnt, recv)

    def _clock_loop(self) -> None:
        while not self._clock_stop.wait(self._clock_interval):
            if not self.connected:
                continue
            try:
                self.sample_clock()
            except DeviceDisconnectedError as exc:
                self.last_error = exc
            except DeviceError as exc:         # a lost sample is not fatal; keep the reason
                self.last_error = exc

    def set_clock_interval(self, seconds: float) -> None:
        """Change how often the clock thread samples (the thread must have been started)."""
        if seconds <= 0:
            raise ValueError(f"clock interval must be > 0 s, got {seconds!r}")
        self._clock_interval = float(seconds)

    def wait_for_clock(self, n: int = 5, timeout: float = 30.0) -> ClockModel:
        deadline = time.monotonic() + timeout
        while not (self.clock.valid and self.clock.n_samples >= n):
            if time.monotonic() > deadline:
                raise DeviceTimeoutError(f"clock model has {self.clock.n_samples} samples after {timeout} s (wanted {n})")
            time.sleep(0.01)
        return self.clock

    def set_rate(self, hz: float) -> float:
        """Set the pulse rate; returns the rate actually produced, 16e6 / (prescaler * (ICR1 + 1))."""
        prescaler, icr1, actual = p.choose_timer(hz)
        with self._lock:
            restart = self.running and prescaler != self.prescaler
            if restart:                      # the prescaler only takes effect at the next S1
                self._write(p.CMD_PAUSE)
            self._write(p.cmd_timer(icr1, prescaler))
            if restart:
                self._write(p.CMD_START)
            self.prescaler, self.icr1 = prescaler, icr1
            self.clock.reset(icr1)
        logger.debug("rate %.4f Hz asked, %.4f Hz set (prescaler %d, ICR1 %d)", hz, actual, prescaler, icr1)
        return actual

    @property
    def rate_hz(self) -> float:
        return p.rate_of(self.prescaler, self.icr1)

    def start(self) -> None:
        with self._lock:
            self._write(p.CMD_START)
            self.running = True

    def stop(self) -> None:
        """Pause the pulses (S2): count and TCNT1 are kept. From the host, this also cancels a pending
        host-timed stop (which would otherwise take a short count for an early S2 and start the box again)."""
        hs = self.host_stop
        if hs is not None and not hs.is_current_thread():
            hs.cancel()
        with self._lock:
            self._write(p.CMD_PAUSE)
            self.running = False

    def reset(self) -> None:
        """Stop and zero (S0): the next pulse is labrig pulse 0."""
        with self._lock:
            self._write(p.CMD_STOP_RESET)
            self.running = False
            self.clock.reset(self.icr1)

    def synchronize(self, pause: float = 0.0) -> None:
        """Stop and reset, wait ``pause`` s, start: pulse 0 follows this call."""
        self.reset()
        if pause > 0:
            time.sleep(pause)
        self.start()

    def pulses(self, n: int, *, wait: bool = False, timeout: float | None = None) -> None:
        """Emit labrig pulses 0..n-1 and stop.

        labrig firmware: exactly n (``X=``, the timer stops itself). Straw Lab
        v14: ``S1``, then a host thread sends ``S2`` right after pulse n-1's
        falling edge (:mod:`labrig.triggerbox.hoststop`); a late ``S2`` lets
        extra pulses out, which the caller sees in the count.
        """
        if not isinstance(n, int) or not 0 < n <= 0xFFFFFFFF:
            raise ValueError(f"pulse count must be a positive int, got {n!r}")
        target = int(n + self.first_pulse_count)
        if not self.extensions:
            self.host_stop = hoststop.HostStop(self, target)
            with self._lock:
                self.reset()
                self.query()             # a round trip: S0 has run (and forced D9 low) before S1
                self.start()
                self.host_stop.start()
        else:
            with self._lock:
                self.reset()
                box = {}

                def fresh():
                    box["key"] = next(self._keys)
                    return p.cmd_stop_after(target, box["key"]), box["key"]
                cmd, key = fresh()
                self._transact(cmd, "X", key, resend=fresh)     # idempotent: resent after a bad reply
                self.start()
        logger.info("emitting %d pulses at %.4f Hz (%s stop)", n, self.rate_hz,
                    "firmware" if self.extensions else "host-timed S2")
        if wait:
            self.wait_done(n, timeout=timeout if timeout is not None else n / self.rate_hz + 2.0)

    def wait_done(self, n: int, timeout: float) -> int:
        """Block until n pulses are out (poll P); returns the firmware count."""
        deadline = time.monotonic() + timeout
        target = int(n + self.first_pulse_count)
        hs = self.host_stop
        if hs is not None and hs.target == target:
            if not hs.join(timeout):
                raise DeviceTimeoutError(f"the host stop after {n} pulses did not finish within {timeout:.1f} s")
            if hs.error is not None:
                raise DeviceError(f"stopping the triggerbox after {n} pulses failed: {hs.error}") from hs.error
        while True:
            _, count, _, _ = self.query()
            if count >= target:
                self.running = False
                return count
            if time.monotonic() > deadline:
                raise DeviceTimeoutError(f"only {count} of {target} pulses after {timeout:.1f} s")
            time.sleep(min(0.02, max(0.001, (target - count) / self.rate_hz / 2)))

    def analog_out(self, a0: int, a1: int) -> None:
        """Set the two 12-bit MCP4822 channels; waits for the 'O' acknowledgement."""
        seq = next(self._keys)
        self._transact(p.cmd_analog(a0, a1, seq), "O", seq)

    def get_name(self) -> str:
        """Read the 8-byte EEPROM name (N?): 8 raw bytes then the CRC-8 as hex text (1 or 2 digits)."""
        with self._lock:
            self._write(p.CMD_NAME_QUERY)
            raw = self._link.read_exact(p.NAME_LEN + 1)
            tail = self._link.read_exact(1, timeout=0.05, allow_short=True)
            crc_text = raw[-1:] + (tail if tail and tail in b"0123456789ABCDEFabcdef" else b"")
            if tail and crc_text[-1:] != tail:
                self._framer.feed(tail)
            return p.decode_name(raw[:p.NAME_LEN], crc_text)

    def set_name(self, name: str) -> None:
        self.send(p.cmd_set_name(name))

    # ---- reconnect / close ---------------------------------------------------------
    def reconnect(self) -> None:
        """Reopen the port (after an unplug), redo the handshake, restore the rate (and running state)."""
        if self._factory is None:
            raise DeviceError("this triggerbox port cannot be reopened (no port factory)")
        logger.warning("triggerbox: reopening the port and redoing the handshake")
        with self._lock:
            was_running, prescaler, icr1 = self.running, self.prescaler, self.icr1
            try:
                self._link.port.close()
            except Exception:                  # the old port is already gone; closing is best effort
                pass
            self._link.replace(self._link.io(self._factory))
            self._handshake()
            self._write(p.CMD_STOP_RESET)
            self._write(p.cmd_timer(icr1, prescaler))
            self.prescaler, self.icr1, self.running = prescaler, icr1, False
            self.clock.reset(icr1)
            if was_running:
                self.start()

    def close(self) -> None:
        if self._link.closed:
            return
        self._clock_stop.set()
        if self.host_stop is not None:
            self.host_stop.cancel()
        if self._clock_thread is not None and self._clock_thread is not threading.current_thread():
            self._clock_thread.join(timeout=2.0)
        with self._lock:
            try:
                self._link.close()
            finally:
                if self._on_close:
                    self._on_close()
