"""Stop a Straw Lab v14 box after N pulses from the host (the box itself cannot: no ``X=``).

Why it exists: labs own boxes flashed with the Straw Lab firmware that their
other software uses; labrig records with them unchanged. The box is started
with ``S1``; this thread polls the pulse count (``P``) and predicts from
(count, TCNT1) when the falling edge of the last wanted pulse happens, then
sends ``S2`` just after it, inside the low gap before the next rising edge
(3.5 ms at 250 Hz). The prediction takes the reply's arrival as the latch
time (the latest it can be), so ``S2`` is never early; if it were (the count
is short after ``S2``), the box is restarted with ``S1`` and stopped again.
A late ``S2`` lets extra pulses out: the final count says how many, and the
recorder keeps pulses 0..N-1 and records the rest in the trial summary.
"""
from __future__ import annotations

import logging
import threading
import time

from labrig.errors import DeviceError
from labrig.triggerbox import protocol as p

logger = logging.getLogger(__name__)

COARSE_S = 0.05        # farther than this from the last falling edge: sleep and ask again
GUARD_S = 0.3e-3       # S2 this long after the predicted falling edge


class HostStop:
    """One host-timed stop: ``start()``, then ``join()``; ``final_count`` is the count after S2."""

    def __init__(self, box, target: int) -> None:
        self.box, self.target = box, int(target)
        self.final_count: int | None = None
        self.restarts = 0                      # S2 that came too early (then S1 again)
        # the final stop read TCNT1 = 0: either in the low gap (simavr reads 0 from a stopped timer) or
        # exactly at BOTTOM, where D9 has just risen and one more pulse reached the cameras uncounted
        self.at_bottom = False
        self._first: tuple[float, float] | None = None    # (pulse phase, host time) of the first reply
        self.error: BaseException | None = None
        self._cancel = threading.Event()
        self._thread = threading.Thread(target=self._run, name="triggerbox-hoststop", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def cancel(self) -> None:
        self._cancel.set()

    def is_current_thread(self) -> bool:
        """True when called from this stop's own thread (its S2 is not a cancel)."""
        return threading.current_thread() is self._thread

    def join(self, timeout: float | None = None) -> bool:
        self._thread.join(timeout)
        return not self._thread.is_alive()

    @property
    def done(self) -> bool:
        return self.final_count is not None or self.error is not None

    def _fall_time(self, count: int, tcnt: int, recv: float, target: int) -> float:
        """Host time of the falling edge that makes the count reach *target*.

        The tick length is the nominal one, or the one the box's replies show
        once they span 5 periods (a box, or an emulator, whose clock runs off).
        """
        box = self.box
        period = box.icr1 + 1
        tick = box.prescaler / p.F_CPU
        phase = count + tcnt / period
        if self._first is None:
            self._first = (phase, recv)
        elif phase - self._first[0] > 5:
            tick = (recv - self._first[1]) / ((phase - self._first[0]) * period)
        to_next = (p.OCR1A + 1 - tcnt) % period or period
        return recv + (to_next + (target - count - 1) * period) * tick

    def _run(self) -> None:
        box = self.box
        stop_at = self.target
        try:
            while not self._cancel.is_set():
                _, count, tcnt, recv = box.query()
                if count < stop_at:
                    wait = self._fall_time(count, tcnt, recv, stop_at) - time.monotonic()
                    if wait > COARSE_S:
                        self._cancel.wait(min(wait - COARSE_S / 2, 0.5))
                        continue
                    time.sleep(max(0.0, wait + GUARD_S))
                if self._cancel.is_set():          # the host stopped the trial meanwhile (a cancel)
                    return
                box.stop()
                _, count, tcnt, _ = box.query()
                # stopped in the low gap: done. (TCNT1 = 0 is read as low: simavr reads 0 from a stopped
                # timer; on silicon stopping exactly at BOTTOM is 1 tick in ICR1 + 1.)
                if count >= stop_at and (tcnt > p.OCR1A or tcnt == 0):
                    self.at_bottom = tcnt == 0
                    self.final_count = count
                    if count > self.target:
                        logger.info("host stop: %d extra pulse(s) after pulse count %d", count - self.target,
                                    self.target)
                    return
                if count >= stop_at:
                    # stopped while a later pulse was high (S2 came late): let that pulse end, so it is
                    # counted and D9 is low, then stop again
                    stop_at = count + 1
                else:
                    self.restarts += 1
                    logger.warning("host stop: S2 came before the last pulse (count %d < %d): restarting",
                                   count, stop_at)
                if self._cancel.is_set():
                    return
                box.start()
        except DeviceError as exc:
            self.error = exc
            logger.warning("host stop failed: %s", exc)
