import math

import pytest

from labrig.acquire.mapping import PulseMapper

R = 250.0


def ts(k):                         # camera timestamp of pulse k (arbitrary camera clock origin)
    return 12.5 + k / R


def kinds(m):
    return [e.kind for e in m.events]


def test_clean_sequence_maps_counter_to_pulse():
    m = PulseMapper(5, R)
    assert [m.add(c, ts(c - 1)) for c in range(1, 6)] == [0, 1, 2, 3, 4]
    assert m.events == []


def test_transport_gap_leaves_hole_not_shift():
    m = PulseMapper(10, R)
    got = [m.add(c, ts(c - 1)) for c in (1, 2, 5, 6)]     # counters 3, 4 lost in transport
    assert got == [0, 1, 4, 5]
    assert kinds(m) == ["transport_gap"]


def test_missed_trigger_found_by_timestamps():
    """Counter does not advance for a trigger the camera missed; timing shows the skipped pulse."""
    m = PulseMapper(10, R)
    got = [m.add(1, ts(0)), m.add(2, ts(1)), m.add(3, ts(3)), m.add(4, ts(4))]
    assert got == [0, 1, 3, 4]
    assert kinds(m) == ["missed_trigger"]


def test_without_timestamps_counter_is_trusted():
    m = PulseMapper(10, R, use_timestamps=False)
    assert [m.add(1), m.add(2), m.add(3)] == [0, 1, 2]
    m2 = PulseMapper(10, R)
    assert [m2.add(1, math.nan), m2.add(3, math.nan)] == [0, 2]


def test_ambiguous_timing_falls_back_to_counter():
    m = PulseMapper(10, R)
    m.add(1, ts(0))
    assert m.add(2, ts(0) + 1.5 / R) == 1     # half-way between 1 and 2 periods: not trusted


def test_first_frames_lost():
    m = PulseMapper(10, R)
    assert m.add(3, ts(2)) == 2
    assert kinds(m) == ["transport_gap"]


def test_extra_frames_and_duplicates_rejected():
    m = PulseMapper(3, R)
    assert [m.add(1, ts(0)), m.add(2, ts(1)), m.add(3, ts(2))] == [0, 1, 2]
    assert m.add(4, ts(3)) is None
    assert kinds(m) == ["extra_frame"]
    m2 = PulseMapper(5, R, use_timestamps=False)
    m2.add(1)
    assert m2.add(1) is None and kinds(m2) == ["duplicate"]


def test_validation():
    with pytest.raises(ValueError, match="n_pulses"):
        PulseMapper(0, R)
    with pytest.raises(ValueError, match="rate"):
        PulseMapper(5, 0)
    with pytest.raises(ValueError, match="tolerance"):
        PulseMapper(5, R, tolerance=0.7)


def test_glitch_edge_within_a_period_is_discarded_without_shift():
    m = PulseMapper(10, R)
    got = [m.add(1, ts(0)), m.add(2, ts(0) + 0.0005), m.add(3, ts(1)), m.add(4, ts(2))]
    assert got == [0, None, 1, 2]
    assert kinds(m) == ["stray_frame"]
