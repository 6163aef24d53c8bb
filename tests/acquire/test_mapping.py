"""Counter-first mapping: the camera's counter decides the row; timestamps only cross-check it."""
import numpy as np
import pytest

from labrig.acquire.mapping import PulseMapper, counter_check, timestamp_check

R = 250.0


def ts(k):                         # camera timestamp of pulse k (arbitrary camera clock origin)
    return 12.5 + k / R


def kinds(m):
    return [e.kind for e in m.events]


def test_clean_sequence_maps_counter_to_pulse():
    m = PulseMapper(5, R)
    assert [m.add(c, ts(c - 1)) for c in range(1, 6)] == [0, 1, 2, 3, 4]
    assert m.events == [] and m.counted == 5


def test_transport_gap_leaves_hole_not_shift():
    m = PulseMapper(10, R)
    got = [m.add(c, ts(c - 1)) for c in (1, 2, 5, 6)]     # counters 3, 4 lost in transport
    assert got == [0, 1, 4, 5]
    assert kinds(m) == ["transport_gap"] and m.events[0].frame == 2


@pytest.mark.parametrize("seed", range(5))
def test_timestamps_never_move_a_frame(seed):
    """Jitter up to a whole period, late and early trigger stamps, counter gaps: every frame in its counter row.

    The old timestamp-led mapper put 40 of 200 rows wrong with stamps 1.5-2.6 ms late at 250 Hz.
    """
    rng = np.random.default_rng(seed)
    n = 300
    gaps = set(rng.choice(n, 12, replace=False).tolist())
    m = PulseMapper(n, R)
    rows = []
    for k in range(n):
        if k in gaps:
            continue
        jitter = rng.uniform(-1.0, 1.0) / R                       # up to a whole period either way
        late = rng.uniform(1.5e-3, 2.6e-3) if k % 3 else -rng.uniform(0, 3.9e-3)
        rows.append((k, m.add(k + 1, ts(k) + jitter + late)))
    assert all(k == got for k, got in rows)
    assert [e.frame for e in m.events if e.kind == "transport_gap"] == sorted(
        g for g in gaps if g - 1 not in gaps)


def test_early_frame_is_not_a_stray():
    """A frame arriving 0.5 ms after the previous one (an early stamp) is kept at its counter row."""
    m = PulseMapper(10, R)
    assert [m.add(1, ts(0)), m.add(2, ts(0) + 0.0005), m.add(3, ts(2))] == [0, 1, 2]
    assert m.events == []


def test_first_frames_lost():
    m = PulseMapper(10, R)
    assert m.add(3, ts(2)) == 2
    assert kinds(m) == ["transport_gap"]


def test_extra_frames_and_duplicates_rejected():
    m = PulseMapper(3, R)
    assert [m.add(1, ts(0)), m.add(2, ts(1)), m.add(3, ts(2))] == [0, 1, 2]
    assert m.add(4, ts(3)) is None and m.add(5, ts(4)) is None
    assert kinds(m) == ["extra_frame"] and m.extra_frames == 2
    m2 = PulseMapper(5, R)
    m2.add(1)
    assert m2.add(1) is None and kinds(m2) == ["duplicate"]
    m3 = PulseMapper(5, R, first_counter=4)
    assert m3.add(2) is None and kinds(m3) == ["counter_jump"]


def test_validation():
    with pytest.raises(ValueError, match="n_pulses"):
        PulseMapper(0, R)
    with pytest.raises(ValueError, match="rate"):
        PulseMapper(5, 0)


def test_timestamp_check_reports_disagreement_per_frame():
    rows = np.arange(100)
    t = ts(rows) + 2.0e-3                       # a constant trigger delay is not a disagreement
    t[40] += 1.0 / R                            # this frame's stamp points at pulse 41
    c = timestamp_check(rows, t, R, 100)
    assert c.disagree == [40] and abs(c.offsets[40] - 1) < 1e-6 and abs(c.offsets[0]) < 1e-6
    d = c.to_dict()
    assert d["n_disagree"] == 1 and d["disagree_rows"] == [40]


def test_counter_check_against_box_count():
    rows = np.arange(49)
    timing = timestamp_check(rows, ts(np.r_[np.arange(10), np.arange(11, 50)]), R, 50)
    assert timing.disagree[0] == 10            # a missed trigger at pulse 10: stamps one period late from there
    w = counter_check("cam1", 49, 49, 50, 50, {"missed_triggers": 1}, timing)
    assert len(w) == 1 and "counted 49 triggers" in w[0] and "emitted 50" in w[0] and "pulse 10" in w[0]
    assert counter_check("cam1", 50, 50, 50, 50, {}, None) == []
    # the last frame lost in transport: the counter never showed 50, the skip counter did
    assert counter_check("cam1", 49, 49, 50, 50, {"transport_skipped": 1}, None) == []
    # a Straw Lab box stopped by the host after 2 extra pulses: not a mismatch
    assert counter_check("cam1", 51, 50, 52, 50, {}, None) == []
    assert "stray edge" in counter_check("cam1", 51, 50, 50, 50, {}, None)[0]
