"""Map each received frame of one camera to the trigger pulse that made it: counter first (pure logic).

Why it exists: the worst failure a rig can have is a frame stored under the
wrong pulse, so that 3D reconstruction pairs the wrong frames and nothing
looks wrong. Frames are therefore never numbered by arrival order, and never
by timestamps either: the row of a frame is decided by the camera's own
acquisition counter (Ximea ``acq_nframe``, reset only by starting
acquisition, which happens before the first pulse). Its value for pulse 0 is
fixed at arming (``first_counter``), so row = counter - first_counter; a gap
in the counter is a frame lost in transport or in the API: a missing row at
exactly that pulse.

The counter is checked against the box's pulse count at the end of a trial
(:func:`counter_check`): a camera that counted fewer triggers than the box
emitted missed a trigger (sensor busy), one that counted more saw a stray
edge; either is reported loudly, and the sensor timing check before a trial
(:mod:`labrig.acquire.sensor_timing`) is what prevents it.

Hardware timestamps are only a cross-check (:func:`timestamp_check`): each
frame's timestamp is compared with the time its row predicts, the offset is
stored per frame (in pulse periods) and summarised; a disagreement is
reported, never used to move or drop a frame. (Trigger timestamps 1.5-2.6 ms
late at 250 Hz once made a timestamp-led mapper put 40-198 of 300 frames in
the wrong row.)

Frame index k (0-based) is the k-th pulse of the trial; a counter at or after
``n_pulses`` is an extra pulse (a box that did not stop at N, e.g. Straw Lab
firmware stopped by the host): counted, reported, not stored in a row.
"""
from __future__ import annotations

import dataclasses

import numpy as np

DISAGREE_PERIODS = 0.5     # a timestamp this far from its row's predicted time points at another pulse


@dataclasses.dataclass
class MappingEvent:
    kind: str        # transport_gap, counter_jump, duplicate, extra_frame, stray_frame, counter_mismatch, ...
    frame: int       # the frame index (pulse) the event was found at
    detail: str

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


class PulseMapper:
    """Incremental counter -> pulse-index mapping for one camera.

    ``first_counter`` is the counter the camera reports for the frame of pulse
    0 (1 for Ximea after ``start_acquisition``). ``add`` never looks at the
    timestamp: it is accepted for the record only.
    """

    def __init__(self, n_pulses: int, rate_hz: float, first_counter: int = 1):
        if n_pulses <= 0:
            raise ValueError(f"n_pulses must be positive, got {n_pulses}")
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        self.n_pulses, self.rate_hz, self.first_counter = n_pulses, float(rate_hz), int(first_counter)
        self.last_counter: int | None = None
        self._last_index = -1
        self.extra_frames = 0          # frames whose counter lies at or beyond pulse n_pulses
        self.events: list[MappingEvent] = []

    @property
    def last_index(self) -> int:
        """Row of the latest frame stored (-1 before the first)."""
        return self._last_index

    def expected_next(self) -> int:
        return self._last_index + 1

    @property
    def counted(self) -> int:
        """Triggers the camera accepted up to its latest frame (by its counter)."""
        return 0 if self.last_counter is None else self.last_counter - self.first_counter + 1

    def add(self, counter: int, timestamp: float = float("nan")) -> int | None:
        """Row of a frame with this counter, or None when it belongs to no row of the trial."""
        counter = int(counter)
        k = counter - self.first_counter
        if k < 0:
            self.events.append(MappingEvent("counter_jump", 0, f"counter {counter} is below the value "
                                            f"{self.first_counter} fixed for pulse 0 at arming: not stored"))
            return None
        if self.last_counter is not None and counter <= self.last_counter:
            self.events.append(MappingEvent("duplicate", self._last_index, f"counter {counter} after "
                                            f"{self.last_counter} (did the counter restart?): not stored"))
            return None
        prev = self.counted
        self.last_counter = counter
        if k > prev:
            lost = range(prev, min(k, self.n_pulses))
            if len(lost):
                self.events.append(MappingEvent("transport_gap", prev, f"{len(lost)} frame(s) lost before counter "
                                                f"{counter}: pulse(s) {lost.start}..{lost.stop - 1} missing"))
        if k >= self.n_pulses:
            self.extra_frames += 1
            if self.extra_frames == 1:
                self.events.append(MappingEvent("extra_frame", k, f"frame of pulse {k} >= the trial's "
                                                f"{self.n_pulses} pulses (counter {counter}): not stored"))
            return None
        self._last_index = k
        return k


@dataclasses.dataclass
class TimingCheck:
    """Cross-check of one camera's timestamps against its counter rows (never used to place frames)."""
    offsets: np.ndarray            # per row, in periods: timestamp minus the time its row predicts (NaN: none)
    disagree: list[int]            # rows whose timestamp points at another pulse (|offset| >= 0.5)
    max_abs: float                 # periods
    rms: float                     # periods

    def to_dict(self, limit: int = 200) -> dict:
        ok = np.isfinite(self.offsets)
        return {"rows_checked": int(ok.sum()), "n_disagree": len(self.disagree),
                "disagree_rows": self.disagree[:limit], "disagree_offsets_periods":
                [round(float(self.offsets[k]), 3) for k in self.disagree[:limit]],
                "max_abs_offset_periods": round(self.max_abs, 4), "rms_offset_periods": round(self.rms, 4)}


def timestamp_check(rows: np.ndarray, cam_ts: np.ndarray, rate_hz: float, n_rows: int) -> TimingCheck:
    """Offsets (periods) of each row's timestamp from the line the counter rows predict.

    The line has the nominal slope 1/rate (refined by a fit when it is clean)
    and is anchored on the trial's first frames (median of the first 5), where
    the counter is freshest: a constant trigger delay of any size is not a
    disagreement, a frame whose time points at another pulse is, and after a
    missed trigger the frames from the miss on disagree by one period.
    """
    offsets = np.full(n_rows, np.nan)
    rows = np.asarray(rows, int)
    t = np.asarray(cam_ts, float)
    ok = np.isfinite(t)
    rows, t = rows[ok], t[ok]
    if len(rows) == 0:
        return TimingCheck(offsets, [], float("nan"), float("nan"))
    period = 1.0 / rate_hz
    r = (t - t[0]) / period - (rows - rows[0])
    r = r - np.median(r[:5])
    inl = np.abs(r) < 0.25
    if inl.sum() >= 10 and np.ptp(rows[inl]) > 0:       # refine the slope (camera clock vs box clock)
        slope, icpt = np.polyfit(rows[inl], t[inl], 1)
        if abs(slope * rate_hz - 1) < 1e-3:
            r = (t - (icpt + rows * slope)) / period
            r = r - np.median(r[:5])
    offsets[rows] = r
    disagree = [int(k) for k in rows[np.abs(r) >= DISAGREE_PERIODS]]
    return TimingCheck(offsets, disagree, float(np.max(np.abs(r))), float(np.sqrt(np.mean(r ** 2))))


def counter_check(name: str, counted: int, received: int, emitted: int | None, n_pulses: int,
                  counters: dict, timing: TimingCheck | None) -> list[str]:
    """Warnings when a camera's counter disagrees with the box's pulse count (empty when they agree).

    *counted* is the camera's own trigger count (its latest counter); frames
    lost at the end of the trial advanced the counter unseen, so the camera's
    skipped-frame counters are added to its frames when it reports them.
    *emitted* is the box's pulse count for the trial (None when unreachable);
    pulses beyond *n_pulses* (a box stopped by the host) count on both sides.
    """
    if emitted is None:
        return []
    skipped = sum(v for k, v in counters.items() if k in ("transport_skipped", "api_skipped") and isinstance(v, int))
    accepted = max(counted, received + skipped)
    where = ""
    if timing is not None and timing.disagree:
        where = f"; its timestamps disagree with its rows from pulse {timing.disagree[0]} on"
    if min(accepted, n_pulses) < min(emitted, n_pulses):
        missed = counters.get("missed_triggers")
        why = f" (the camera reports {missed} missed trigger(s))" if missed else ""
        return [f"{name}: its frame counter counted {min(accepted, n_pulses)} triggers but the triggerbox emitted "
                f"{min(emitted, n_pulses)} pulses{why}: a trigger was missed (sensor busy?), so its rows after the "
                f"miss hold later pulses' frames{where}; check the sensor timing with `labrig doctor`"]
    if accepted > emitted:
        return [f"{name}: its frame counter counted {accepted} triggers but the triggerbox emitted {emitted} "
                f"pulses: a stray edge on its trigger input advanced it{where}"]
    return []


def cross_check(name: str, mapper: PulseMapper, buf, counters: dict, emitted: int | None) -> tuple[dict, list[str], str]:
    """After a trial: (timestamp cross-check as a summary event, warnings, counter-mismatch message or "").

    *buf* is the camera's trial buffer (``received``, ``cam_ts`` per row).
    """
    rows = np.flatnonzero(buf.received)
    timing = timestamp_check(rows, buf.cam_ts[rows], mapper.rate_hz, mapper.n_pulses)
    event = {"kind": "timestamp_cross_check", "frame": -1,
             "detail": "camera timestamps vs counter rows (offsets in periods; never used to place frames)",
             **timing.to_dict(),
             "offsets_periods": [None if not np.isfinite(v) else round(float(v), 3) for v in timing.offsets]}
    warnings = []
    mismatch = counter_check(name, mapper.counted, int(buf.received.sum()), emitted, mapper.n_pulses, counters,
                             timing)
    warnings += mismatch
    if timing.disagree:
        warnings.append(f"{name}: the timestamps of {len(timing.disagree)} frame(s) point at another pulse than "
                        f"their counter row (first at pulse {timing.disagree[0]}, max offset "
                        f"{timing.max_abs:.2f} periods); frames stay in their counter rows")
    return event, warnings, "; ".join(mismatch)
