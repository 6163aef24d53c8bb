"""ClockModel on synthetic samples: gain/offset recovery, falling-edge correction, rtt filter, outliers."""
from __future__ import annotations

import numpy as np
import pytest

from labrig.errors import DeviceError
from labrig.triggerbox import protocol as p
from labrig.triggerbox.clock import ClockModel


def synth(rng, n=60, rate=250.0, icr1=7999, t0=100.0, jitter=20e-6, bt=p.BYTE_TIME_S):
    """Samples as a real link makes them: request 2 bytes, latch, reply 10 bytes."""
    rows = []
    for i in range(n):
        latch = t0 + 0.1 * i + rng.uniform(0, 0.004)
        phase = (latch - t0) * rate
        k = int(np.floor(phase))
        tcnt = int(round((phase - k) * (icr1 + 1))) % (icr1 + 1)
        count = k + (1 if tcnt > p.OCR1A else 0)          # counted at the falling edge
        d = rng.uniform(50e-6, 200e-6)
        send = latch - 2 * bt - d + rng.normal(0, jitter)
        recv = latch + 10 * bt + d + rng.normal(0, jitter)
        rows.append((send, count, tcnt, recv))
    return rows


def test_recovers_gain_offset_and_predicts_pulse_times():
    rng = np.random.default_rng(1)
    m = ClockModel(icr1=7999)
    for r in synth(rng):
        m.add_sample(*r)
    assert m.gain == pytest.approx(1 / 250, rel=1e-5)
    assert m.pulse_to_time(0) == pytest.approx(100.0, abs=50e-6)
    assert m.time_to_pulse(101.0) == pytest.approx(250.0, abs=0.02)
    assert m.residual < 60e-6
    assert m.samples.shape == (60, 4)


def test_without_the_falling_edge_correction_the_fit_would_be_ms_off():
    rng = np.random.default_rng(2)
    rows = synth(rng)
    naive = np.array([c + t / 8000 for _, c, t, _ in rows])
    times = np.array([(s + r) / 2 for s, _, _, r in rows])
    res = times - np.polyval(np.polyfit(naive, times, 1), naive)
    m = ClockModel(icr1=7999)
    for r in rows:
        m.add_sample(*r)
    assert np.sqrt(np.mean(res ** 2)) > 10 * m.residual


def test_asymmetric_reply_bias_is_modelled():
    rng = np.random.default_rng(3)
    m = ClockModel(icr1=7999)
    plain = ClockModel(icr1=7999, byte_time=0.0)             # plain send + rtt/2
    for r in synth(rng, jitter=0):
        m.add_sample(*r)
        plain.add_sample(*r)
    assert abs(m.pulse_to_time(0) - 100.0) < 20e-6
    assert plain.pulse_to_time(0) - 100.0 == pytest.approx(4 * p.BYTE_TIME_S, abs=30e-6)


def test_long_round_trips_and_outliers_are_rejected():
    rng = np.random.default_rng(4)
    m = ClockModel(icr1=7999, rtt_limit=0.005)
    rows = synth(rng)
    for i, (s, c, t, r) in enumerate(rows):
        if i % 10 == 3:
            r += 0.02                                        # long round trip: dropped
        if i % 10 == 7:
            s += 0.003                                       # a late send stamp: an outlier
            r += 0.003
        m.add_sample(s, c, t, r)
    assert m.fit["n_rtt_dropped"] == 6 and m.fit["n_rejected"] >= 5
    assert m.gain == pytest.approx(1 / 250, rel=1e-5)
    assert m.residual < 100e-6


def test_needs_samples_before_predicting_and_resets():
    m = ClockModel()
    with pytest.raises(DeviceError, match="no fit"):
        m.pulse_to_time(3)
    with pytest.raises(ValueError):
        m.add_sample(2.0, 0, 0, 1.0)
    m.add_sample(0.0, 1, 0, 0.001)
    m.add_sample(1.0, 26, 0, 1.001)
    assert m.valid
    m.reset()
    assert not m.valid and m.samples.shape == (0, 4)


def test_slow_round_trips_within_the_limit_are_not_trusted():
    """A reply read 3 ms late (scheduler) passes a 10 ms limit but would bias the midpoint by 1.5 ms."""
    rng = np.random.default_rng(5)
    m = ClockModel(icr1=7999, rtt_limit=0.010, reject_k=1e9)     # outlier rejection off: the rtt filter alone
    for i, (s, c, t, r) in enumerate(synth(rng)):
        m.add_sample(s, c, t, r + (0.003 if i % 3 == 0 else 0.0))
    assert m.fit["n_rtt_dropped"] == 20
    assert abs(m.pulse_to_time(0) - 100.0) < 60e-6
