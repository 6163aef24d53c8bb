"""ClockModel: maps triggerbox pulse numbers to host time and back (pure maths, no I/O).

Each sample is one ``P`` query: host send time, latched pulse count, fraction
TCNT1/(ICR1+1), host receive time. The model

- takes the device latch time as ``send + (rtt - asym)/2`` where
  ``asym = (reply_bytes - request_bytes) * byte_time``: the 10-byte reply takes
  longer on the wire than the 2-byte request, so the plain midpoint is late by
  ~0.35 ms at 115200 baud (shared/reference/triggerbox-protocol.md);
- corrects the falling-edge count (``protocol.pulse_phase``): a sample latched
  while the pulse is high has not yet counted it;
- drops samples whose round trip exceeds ``rtt_limit``, and within the fit
  window those more than ``rtt_slack`` above the window's fastest round trip
  (a slow round trip is a late, asymmetric one: scheduler or USB delay), keeping
  at least the fastest third;
- fits ``host_time = gain * phase + offset`` by least squares over the last
  ``window`` accepted samples, rejecting outliers (robust MAD threshold) and
  refitting.

labrig pulse k (0-based, the k-th electrical pulse since the reset) has phase
``k + first_pulse_phase``; ``first_pulse_phase`` is 0 for the labrig firmware
by construction (see firmware/triggerbox/README.md).
"""
from __future__ import annotations

import threading

import numpy as np

from labrig.errors import DeviceError
from labrig.triggerbox import protocol as p


class ClockModel:
    """Least-squares pulse-number <-> host-time model with rtt filtering and outlier rejection."""

    def __init__(self, *, icr1: int = p.BOOT_ICR1, rtt_limit: float = 0.010, window: int = 100,
                 byte_time: float = p.BYTE_TIME_S, request_len: int = 2, reply_len: int = p.PACKET_LEN,
                 reject_k: float = 4.0, min_threshold: float = 100e-6, first_pulse_phase: float = 0.0,
                 rtt_slack: float = 1e-3) -> None:
        if rtt_limit <= 0 or window < 2:
            raise ValueError(f"rtt_limit must be > 0 and window >= 2, got {rtt_limit!r}, {window!r}")
        self.rtt_limit, self.window, self.rtt_slack = float(rtt_limit), int(window), float(rtt_slack)
        self.byte_time, self.request_len, self.reply_len = float(byte_time), request_len, reply_len
        self.reject_k, self.min_threshold = float(reject_k), float(min_threshold)
        self.first_pulse_phase = float(first_pulse_phase)
        self.icr1 = int(icr1)
        self._lock = threading.RLock()      # the clock thread adds while others convert
        self.reset()

    def reset(self, icr1: int | None = None) -> None:
        """Forget all samples (after S0 or a rate change the count restarts or the scale changes)."""
        with self._lock:
            self._reset(icr1)

    def _reset(self, icr1: int | None) -> None:
        if icr1 is not None:
            self.icr1 = int(icr1)
        self._rows: list[tuple[float, int, float, float]] = []
        self._phase: list[float] = []
        self._accepted: list[bool] = []
        self.gain = float("nan")
        self.offset = float("nan")
        self.residual = float("nan")
        self.n_samples = 0
        self.fit: dict = {"valid": False, "n_used": 0, "n_rejected": 0, "n_rtt_dropped": 0}

    # ---- samples -----------------------------------------------------------
    @property
    def asymmetry(self) -> float:
        return (self.reply_len - self.request_len) * self.byte_time

    def sample_time(self, send_t: float, recv_t: float) -> float:
        return send_t + ((recv_t - send_t) - self.asymmetry) / 2.0

    def add_sample(self, send_t: float, count: int, tcnt: int, recv_t: float) -> bool:
        """Add one P-query sample; returns True when it passed the rtt filter."""
        if recv_t < send_t:
            raise ValueError(f"receive time {recv_t} is before send time {send_t}")
        with self._lock:
            frac = tcnt / (self.icr1 + 1)
            self._rows.append((float(send_t), int(count), frac, float(recv_t)))
            self._phase.append(p.pulse_phase(int(count), int(tcnt), self.icr1))
            ok = (recv_t - send_t) <= self.rtt_limit
            self._accepted.append(ok)
            self._refit()
            return ok

    @property
    def samples(self) -> np.ndarray:
        """Raw samples (K, 4): [send_t, count, frac, recv_t], frac = TCNT1 / (ICR1 + 1)."""
        with self._lock:
            if not self._rows:
                return np.zeros((0, 4))
            return np.asarray(self._rows, dtype=float)

    # ---- fit ---------------------------------------------------------------
    def _refit(self) -> None:
        idx = [i for i, ok in enumerate(self._accepted) if ok][-self.window:]
        n_rtt = self._accepted.count(False)
        if len(idx) > 3:
            rtt = np.array([self._rows[i][3] - self._rows[i][0] for i in idx])
            fast = rtt <= rtt.min() + self.rtt_slack
            keep_n = max(3, len(idx) // 3)
            if fast.sum() < keep_n:
                fast = np.zeros(len(idx), bool)
                fast[np.argsort(rtt, kind="stable")[:keep_n]] = True
            n_rtt += int(len(idx) - fast.sum())
            idx = [i for i, f in zip(idx, fast) if f]
        if len(idx) < 2:
            self.fit = {"valid": False, "n_used": len(idx), "n_rejected": 0, "n_rtt_dropped": n_rtt}
            return
        x = np.array([self._phase[i] for i in idx])
        y = np.array([self.sample_time(self._rows[i][0], self._rows[i][3]) for i in idx])
        keep = np.ones(len(x), bool)
        for _ in range(4):
            if np.ptp(x[keep]) <= 0:
                break
            gain, offset = _line(x[keep], y[keep])
            res = y - (gain * x + offset)
            med = np.median(res[keep])
            mad = 1.4826 * np.median(np.abs(res[keep] - med))
            thr = max(self.reject_k * mad, self.min_threshold)
            new_keep = np.abs(res - med) <= thr
            if new_keep.sum() < 2 or np.array_equal(new_keep, keep):
                break
            keep = new_keep
        if np.ptp(x[keep]) <= 0:
            self.fit = {"valid": False, "n_used": int(keep.sum()), "n_rejected": 0, "n_rtt_dropped": n_rtt}
            return
        gain, offset = _line(x[keep], y[keep])
        res = y[keep] - (gain * x[keep] + offset)
        self.gain, self.offset = float(gain), float(offset)
        self.residual = float(np.sqrt(np.mean(res ** 2)))
        self.n_samples = int(keep.sum())
        self.fit = {"valid": True, "gain": self.gain, "offset": self.offset, "residual_rms": self.residual,
                    "residual_max": float(np.max(np.abs(res))), "n_used": self.n_samples,
                    "n_rejected": int(len(keep) - keep.sum()), "n_rtt_dropped": n_rtt,
                    "rtt_limit": self.rtt_limit, "asymmetry": self.asymmetry, "icr1": self.icr1,
                    "ocr1a": p.OCR1A, "first_pulse_phase": self.first_pulse_phase,
                    "stamp": "count + frac - (frac*(icr1+1) > ocr1a)",
                    "rate_hz": float(1.0 / self.gain) if self.gain else float("nan")}

    @property
    def valid(self) -> bool:
        return bool(self.fit.get("valid"))

    def _need_fit(self) -> None:
        if not self.valid:
            raise DeviceError("the triggerbox clock model has no fit yet (need >= 2 good samples "
                              "spanning more than one pulse); wait for samples first")

    def _snapshot(self) -> tuple[float, float]:
        with self._lock:
            self._need_fit()
            return self.gain, self.offset

    def pulse_to_time(self, index):
        """Host time of labrig pulse ``index`` (scalar or array)."""
        gain, offset = self._snapshot()
        return _out(gain * (np.asarray(index, dtype=float) + self.first_pulse_phase) + offset)

    def time_to_pulse(self, t):
        """Fractional labrig pulse number at host time ``t`` (scalar or array)."""
        gain, offset = self._snapshot()
        return _out((np.asarray(t, dtype=float) - offset) / gain - self.first_pulse_phase)


def _line(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares y = a x + b, centred for precision (x can be ~1e6, y ~1e5)."""
    xm, ym = x.mean(), y.mean()
    dx = x - xm
    a = float(np.dot(dx, y - ym) / np.dot(dx, dx))
    return a, float(ym - a * xm)


def _out(a: np.ndarray):
    return float(a) if a.ndim == 0 else a
