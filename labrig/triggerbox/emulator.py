"""Pure-Python model of the triggerbox firmware: protocol state machine and Timer1 pulses.

No I/O and no clock of its own: every call takes the time ``t`` (seconds, any
monotonic origin), so tests drive it exactly and instantly, and
:mod:`labrig.triggerbox.ports` drives it in real time for the simulated rig.

Timer1 is modelled tick by tick in closed form (mode 14, TOP = ICR1, D9 high
from BOTTOM until TCNT1 passes OCR1A = 1000, count incremented at that falling
edge). Two flavours:

- ``"labrig"`` (our firmware): a fresh start (after boot or ``S0``) forces D9
  high as the timer starts from BOTTOM, so the first compare match ends a real
  pulse: electrical pulse k has phase k
  (``protocol.pulse_phase``) and its falling edge makes the count k + 1.
  Supports ``I?`` and ``X=`` (exactly-N). For ``name_window`` s after a reset
  it answers the arduino-udev ``N?`` and stores ``N=`` (9600 baud on the
  wire); any other byte ends that window at once.
- ``"strawlab"`` (firmware v14 on silicon): a fresh start runs from TCNT1 = 0
  with D9 low, so the first compare match counts a pulse that never appeared:
  the first electrical pulse has phase 1. During the ~5 s name-handshake
  window after a reset only ``N?`` / ``N=`` are served (arduino-udev), other
  input is lost; unknown pairs are dropped two bytes at a time.

Both: ``S1`` applies the latest ``T=`` (ICR1 and prescaler), also while
running, as v14 does.

Pulse listeners ``fn(index, t)`` are called at every electrical rising edge on
D9, index 0-based since the last reset (``S0`` or power-on).
"""
from __future__ import annotations

import struct
from collections import deque
from typing import Callable

from labrig.triggerbox import protocol as p

PulseListener = Callable[[int, float], None]
CMD_TIMEOUT_S = 0.05     # the firmware abandons a command whose extra bytes stall this long


class FirmwareEmulator:
    """The firmware as a state machine over explicit time."""

    def __init__(self, flavor: str = "labrig", *, t0: float = 0.0, boot_delay: float | None = None,
                 name: bytes = b"labrig\0\0", record_edges: int = 100_000, name_window: float = 5.0) -> None:
        if flavor not in ("labrig", "strawlab"):
            raise ValueError(f"flavor must be 'labrig' or 'strawlab', got {flavor!r}")
        self.flavor = flavor
        self.boot_delay = (5.0 if flavor == "strawlab" else 0.0) if boot_delay is None else float(boot_delay)
        self.name_window = float(name_window) if flavor == "labrig" else self.boot_delay
        self._eeprom_name = p.encode_name(name)
        self._listeners: list[PulseListener] = []
        self.edges: deque[tuple[float, int]] = deque(maxlen=record_edges)   # (t, level) of D9
        self.rx_log: deque[tuple[float, bytes]] = deque(maxlen=record_edges)  # (t, command executed)
        self.tx_log: deque[tuple[float, bytes]] = deque(maxlen=record_edges)  # (t, reply sent)
        self.auto_notify = True
        self._pending: list[tuple[int, float]] = []
        self.analog = (0, 0)
        self.reset(t0)

    # ---- lifecycle ---------------------------------------------------------
    def reset(self, t: float) -> None:
        """Power-on / DTR reset: boots running at /64, ICR1 = 10000 (25 Hz)."""
        self._t = float(t)
        self._boot_until = self._t + self.boot_delay
        self._window_until = self._t + self.name_window
        self._inbuf = bytearray()
        self._partial_since: float | None = None
        self.prescaler, self.icr1 = p.BOOT_PRESCALER, p.BOOT_ICR1
        self.count, self.tcnt, self.level = 0, 0, 0
        self.stop_at = 0
        self.edge_index = 0
        self.running = False
        self._pending_prescaler: int | None = None
        self._start(self._t)

    def add_pulse_listener(self, fn: PulseListener) -> None:
        self._listeners.append(fn)

    def remove_pulse_listener(self, fn: PulseListener) -> None:
        self._listeners.remove(fn)

    @property
    def led(self) -> int:
        """LED on D2: high when stopped, low when running."""
        return 0 if self.running else 1

    @property
    def rate_hz(self) -> float:
        return p.rate_of(self.prescaler, self.icr1)

    # ---- timer model -------------------------------------------------------
    def _f_tick(self) -> float:
        return p.F_CPU / self.prescaler

    def _start(self, t: float) -> None:
        if self.count == 0 and self.tcnt == 0 and self.flavor == "labrig":
            self._set_level(1, t)           # fresh start: D9 forced high (FOC1A), pulse 0 starts now
        self._seg_t, self._seg_tcnt, self._seg_done = t, self.tcnt, 0
        self.running = True

    def _period(self) -> int:
        return self.icr1 + 1

    def _first_wrap(self) -> int:
        """Ticks from segment start to the first BOTTOM (a counter above ICR1 runs to 0xFFFF)."""
        t0 = self._seg_tcnt
        return (0x10000 - t0) if t0 > self.icr1 else (self._period() - t0)

    def _tcnt_at(self, n: int) -> int:
        n1 = self._first_wrap()
        return self._seg_tcnt + n if n < n1 else (n - n1) % self._period()

    def _next_events(self, after: int) -> tuple[int | None, int | None]:
        """(next wrap tick, next compare tick) strictly after tick ``after``."""
        n1, per = self._first_wrap(), self._period()
        wrap = n1 if after < n1 else n1 + ((after - n1) // per + 1) * per
        cmp_ = None
        if self.icr1 >= p.OCR1A:
            off = p.OCR1A + (1 if self.icr1 > p.OCR1A else 0)
            if self._seg_tcnt < off and after < off - self._seg_tcnt:
                cmp_ = off - self._seg_tcnt
            else:
                base = n1 + off
                cmp_ = base if after < base else base + ((after - base) // per + 1) * per
        return wrap, cmp_

    def _ticks(self, t: float) -> int:
        return int((t - self._seg_t) * self._f_tick() + 1e-6)

    def next_event_time(self) -> float | None:
        """Time of the next timer event (edge or count), or None when stopped."""
        if not self.running:
            return None
        wrap, cmp_ = self._next_events(self._seg_done)
        n = wrap if cmp_ is None else min(wrap, cmp_)
        return self._seg_t + n / self._f_tick()

    def advance(self, t: float) -> None:
        """Run the timer up to time t (earlier times are clamped: time never goes back)."""
        t = max(float(t), self._t)
        if self.running:
            target = self._ticks(t)
            while self.running:
                wrap, cmp_ = self._next_events(self._seg_done)
                n = wrap if cmp_ is None else min(wrap, cmp_)
                if n > target:
                    break
                self._seg_done = n
                te = self._seg_t + n / self._f_tick()
                if n == wrap:
                    self._set_level(1, te)
                else:
                    if self.icr1 > p.OCR1A:
                        self._set_level(0, te)
                    self.count = (self.count + 1) & 0xFFFFFFFF
                    if self.stop_at and self.count >= self.stop_at:   # exactly-N: stop in the ISR
                        self.stop_at = 0
                        self.tcnt = self._tcnt_at(n)
                        self.running = False
            if self.running:
                self._seg_done = target
                self.tcnt = self._tcnt_at(target)
        self._t = t
        if self.auto_notify:
            self.flush_listeners()

    def _set_level(self, level: int, t: float) -> None:
        if level == self.level:
            return
        self.level = level
        self.edges.append((t, level))
        if level:
            self._pending.append((self.edge_index, t))
            self.edge_index += 1

    def flush_listeners(self) -> None:
        """Deliver the rising edges found so far to the listeners (in order)."""
        pending, self._pending = self._pending, []
        for index, te in pending:
            for fn in list(self._listeners):
                fn(index, te)

    # ---- commands ----------------------------------------------------------
    def _stop(self) -> None:
        self.running = False

    def _packet(self, header: str, value: int) -> bytes:
        return p.encode_packet(header, value, self.count, self.tcnt)

    def uart_baud(self, t: float) -> int:
        """The firmware's UART rate at time t: 9600 in the name window, then 115200."""
        return 9600 if t < self._window_until else p.BAUD

    def handle(self, data: bytes, t: float, baud: int | None = None) -> bytes:
        """Bytes arriving at time t (sent at *baud*, None = always the right rate); returns the reply.

        A byte sent at another rate than the UART's arrives garbled: in the
        labrig firmware's name window that is a framing error, which ends the
        window and drops what is queued; afterwards the byte is simply lost.
        """
        if baud is not None:
            out = bytearray()
            for b in data:
                self.advance(t)
                if baud != self.uart_baud(t):
                    if self.flavor == "labrig" and t < self._window_until:
                        self._window_until = t
                        del self._inbuf[:]
                    continue
                out += self.handle(bytes([b]), t)
            return bytes(out)
        self.advance(t)
        if self._partial_since is not None and t - self._partial_since > CMD_TIMEOUT_S:
            del self._inbuf[:]            # a stalled multi-byte command is abandoned
        self._inbuf.extend(data)
        out = bytearray()
        while t < self._window_until and self._inbuf:
            # arduino-udev window at 9600 baud: "N?" answered, "N=" name crc stored; any other byte
            # ends it early (labrig) or is lost (Straw Lab, whose window always lasts boot_delay)
            buf = self._inbuf
            if buf[0] != ord("N") or (len(buf) >= 2 and buf[1] not in b"?="):
                if self.flavor == "labrig":
                    self._window_until = t
                else:
                    del buf[:1]
            elif len(buf) >= 2 and buf[1] == ord("?"):
                del buf[:2]
                out += self._name_reply()
            elif len(buf) >= 12:
                self._execute(bytes(buf[:12]), t)
                self.rx_log.append((t, bytes(buf[:12])))
                del buf[:12]
            else:
                if self._partial_since is None:
                    self._partial_since = t
                break
        if t < self._window_until:
            return bytes(out)
        if t < self._boot_until:          # bootloader: input lost
            return bytes(out)
        while len(self._inbuf) >= 2:
            need = self._needed(self._inbuf[0], self._inbuf[1])
            if need == 0:                 # not a command: resynchronise
                del self._inbuf[:1 if self.flavor == "labrig" else 2]
                continue
            if len(self._inbuf) < need:
                if self._partial_since is None:
                    self._partial_since = t
                break
            cmd = bytes(self._inbuf[:need])
            del self._inbuf[:need]
            reply = self._execute(cmd, t)
            self.rx_log.append((t, cmd))
            if reply:
                self.tx_log.append((t, reply))
            out += reply
        if len(self._inbuf) < 2 or self._needed(self._inbuf[0], self._inbuf[1]) <= len(self._inbuf):
            self._partial_since = None
        return bytes(out)

    def _needed(self, c: int, v: int) -> int:
        c, v = chr(c), chr(v)
        if c in "VP":
            return 2
        if c == "S" and v in "012":
            return 2
        if c == "N" and v == "?":
            return 2
        if v == "=":
            lengths = {"T": 5, "O": 7, "N": 12}
            if self.flavor == "labrig":
                lengths["X"] = 7
            if c in lengths:
                return lengths[c]
        if self.flavor == "labrig" and c == "I" and v == "?":
            return 2
        return 0

    def _execute(self, cmd: bytes, t: float) -> bytes:
        c, v = chr(cmd[0]), chr(cmd[1])
        if c == "V":
            return self._packet("V", p.PROTOCOL_VERSION)
        if c == "P":
            return self._packet("P", cmd[1])
        if c == "S":
            if v == "0":
                self._stop()
                self.count, self.tcnt, self.edge_index = 0, 0, 0
                if self.flavor == "labrig":
                    self._set_level(0, t)      # S0 forces D9 low (FOC1A) in our firmware
            elif v == "1":
                self._apply_prescaler_on_start()
                if not self.running:
                    self._start(t)
                else:                          # running: the latest T= (ICR1, prescaler) applies now
                    self._seg_t, self._seg_tcnt, self._seg_done = t, self.tcnt, 0
            else:
                self._stop()
            return b""
        if c == "T":
            lo, hi, key = cmd[2], cmd[3], cmd[4]
            running = self.running
            self._stop()
            self.icr1 = hi << 8 | lo
            if self.flavor == "labrig" and self.tcnt > self.icr1:
                self.tcnt = self.icr1      # wrap at the next tick, not after a run to 0xFFFF
            self._pending_prescaler = p.KEY_TO_PRESCALER.get(key, self.prescaler)
            if running:                        # ICR1 changes at once; prescaler at the next S1
                self._seg_t, self._seg_tcnt, self._seg_done = t, self.tcnt, 0
                self.running = True
            else:
                self.prescaler = self._pending_prescaler
            return b""
        if c == "O":
            a0, a1 = struct.unpack("<HH", cmd[2:6])
            self.analog = (a0 & 0x0FFF, a1 & 0x0FFF)
            return self._packet("O", cmd[6])
        if c == "N":
            if v == "?":
                return self._name_reply()
            raw, crc_text = cmd[2:10], cmd[10:12]
            try:
                ok = int(crc_text.decode("ascii"), 16) == p.crc8_maxim(raw)
            except ValueError:
                ok = False
            if ok:
                self._eeprom_name = bytes(raw)
            return b""
        if c == "I":
            return p.encode_packet("I", p.LABRIG_EXTENSION, self.icr1, self.prescaler)
        if c == "X":
            self.stop_at = struct.unpack("<I", cmd[2:6])[0]
            if self.stop_at and self.count >= self.stop_at and self.running:
                self.stop_at = 0
                self._stop()
            return self._packet("X", cmd[6])
        return b""

    def _name_reply(self) -> bytes:
        """8 EEPROM bytes + CRC-8 as upper-case hex without a leading zero (as Arduino's print(HEX))."""
        return self._eeprom_name + f"{p.crc8_maxim(self._eeprom_name):X}".encode()

    def _apply_prescaler_on_start(self) -> None:
        pending = getattr(self, "_pending_prescaler", None)
        if pending is not None:
            self.prescaler = pending
            self._pending_prescaler = None
