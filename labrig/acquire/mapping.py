"""Map each received frame of one camera to the trigger pulse that made it (pure logic, no I/O).

Why it exists: the worst failure a rig can have is a frame stored under the
wrong pulse, so that 3D reconstruction pairs the wrong frames. Frames are
therefore never numbered by arrival order. Each camera's acquisition counter
(Ximea ``acq_nframe``, reset only by starting acquisition, which happens
before the first pulse) says how many triggers the camera accepted; a gap in
it is a frame lost in transport or in the API. A trigger the camera *missed*
(sensor busy) does not advance the counter, so the hardware timestamps are
used as a second witness: at a fixed pulse rate, the time between two frames
says how many pulses passed. When the two disagree and the timing is
unambiguous, the timing wins and the disagreement is reported as an event.
A frame less than one period after the previous one cannot come from the box
(a glitch or stray edge); it is discarded, so it cannot shift later frames.

Frame index k (0-based) is the k-th pulse of the trial; pulses at or after
``n_pulses`` are extra (a box that did not stop) and are rejected.
"""
from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass
class MappingEvent:
    kind: str        # transport_gap, missed_trigger, counter_jump, duplicate, stray_frame, extra_frame
    frame: int       # the frame index the event was found at
    detail: str

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


class PulseMapper:
    """Incremental counter+timestamp -> pulse-index mapping for one camera.

    ``first_counter`` is the counter a camera reports for the first frame after
    arming (1 for Ximea). ``rate_hz`` is the pulse rate; ``tolerance`` is the
    largest fraction of a period by which the timestamp gap may differ from a
    whole number of periods and still be trusted.
    """

    def __init__(self, n_pulses: int, rate_hz: float, first_counter: int = 1, tolerance: float = 0.25,
                 use_timestamps: bool = True):
        if n_pulses <= 0:
            raise ValueError(f"n_pulses must be positive, got {n_pulses}")
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        if not 0 < tolerance < 0.5:
            raise ValueError(f"tolerance must be in (0, 0.5), got {tolerance}")
        self.n_pulses, self.rate_hz, self.first_counter = n_pulses, float(rate_hz), first_counter
        self.tolerance, self.use_timestamps = tolerance, use_timestamps
        self.prev: tuple[int, float, int] | None = None   # (counter, timestamp, frame index)
        self.events: list[MappingEvent] = []

    @property
    def last_index(self) -> int:
        return -1 if self.prev is None else self.prev[2]

    def expected_next(self) -> int:
        return self.last_index + 1

    def _timed_steps(self, dt: float) -> int | None:
        if not self.use_timestamps or not math.isfinite(dt) or dt <= 0:
            return None
        periods = dt * self.rate_hz
        steps = round(periods)
        if steps < 1 or abs(periods - steps) > self.tolerance:
            return None
        return steps

    def add(self, counter: int, timestamp: float = math.nan) -> int | None:
        """Frame index of a frame with this counter/timestamp, or None when it must be discarded."""
        if self.prev is None:
            k = counter - self.first_counter
            if k < 0:
                self.events.append(MappingEvent("counter_jump", 0, f"first counter {counter} < {self.first_counter}"))
                k = 0
            elif k > 0:
                self.events.append(MappingEvent("transport_gap", 0, f"first frame has counter {counter}: "
                                                f"pulses 0..{k - 1} lost"))
        else:
            pc, pt, pk = self.prev
            dc = counter - pc
            dt = timestamp - pt
            if self.use_timestamps and math.isfinite(dt) and dt * self.rate_hz < 1 - self.tolerance:
                # two frames within one period: a glitch or a stray edge, not a pulse of the box
                self.events.append(MappingEvent("stray_frame", pk, f"frame {dt * 1e3:.3f} ms after the previous "
                                                f"one (period {1e3 / self.rate_hz:.3f} ms): discarded"))
                self.prev = (counter, pt, pk)     # the counter moved on; the time grid did not
                return None
            ds = self._timed_steps(dt)
            if ds is not None and ds != dc:
                if dc <= 0:
                    kind = "counter_jump"
                elif ds > dc:
                    kind = "missed_trigger"
                else:
                    kind = "counter_jump"
                self.events.append(MappingEvent(kind, pk + ds, f"counter step {dc} but timestamps say "
                                                f"{ds} pulse(s) ({(timestamp - pt) * 1e3:.3f} ms)"))
                step = ds
            elif dc <= 0:
                self.events.append(MappingEvent("duplicate", pk, f"counter {counter} after {pc}: frame discarded"))
                return None
            else:
                step = dc
            if step > 1 and (ds is None or ds == dc):
                self.events.append(MappingEvent("transport_gap", pk + 1, f"{step - 1} frame(s) lost before "
                                                f"counter {counter}"))
            k = pk + step
        if k >= self.n_pulses:
            self.events.append(MappingEvent("extra_frame", k, f"frame for pulse {k} >= {self.n_pulses} pulses: "
                                            "discarded"))
            return None
        self.prev = (counter, timestamp, k)
        return k
