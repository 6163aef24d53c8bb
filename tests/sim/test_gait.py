"""Gait model: stance paws ride the belt, speeds and stride frequencies, walk and trot, drift."""
from __future__ import annotations

import numpy as np
import pytest

from labrig.sim.gait import PAW_HALF_HEIGHT, GaitConfig, simulate_motion


@pytest.fixture(scope="module")
def motion():
    return simulate_motion(np.random.default_rng(5), 1000, 250.0)


def test_stance_paws_move_with_the_belt(motion):
    m = motion
    dt = 1 / 250.0
    flicked = np.zeros(m.paws.shape[:2], bool)
    for f0, p in m.flicks:
        flicked[max(f0 - 1, 0):f0 + 10, p] = True
    both = m.stance[1:] & m.stance[:-1] & ~flicked[1:] & ~flicked[:-1]
    dx = np.diff(m.paws[..., 0], axis=0)
    np.testing.assert_allclose(dx[both], np.broadcast_to(-m.belt_speed[1:, None] * dt, dx.shape)[both], atol=1e-9)
    z = m.paws[..., 2]
    np.testing.assert_allclose(z[m.stance & ~flicked], np.broadcast_to(PAW_HALF_HEIGHT, z.shape)[m.stance & ~flicked])
    assert (z[~m.stance] >= PAW_HALF_HEIGHT.min() - 1e-9).all()


def test_speeds_frequencies_and_gaits(motion):
    m = motion
    assert 100 <= m.belt_speed.min() and m.belt_speed.max() <= 700
    assert m.belt_speed.max() - m.belt_speed.min() > 200          # varies within the trial
    assert m.stride_hz.max() <= 10.0
    assert (m.trot == 0).any() and (m.trot == 1).any()              # walks and trots
    assert 0.4 < m.stance.mean() < 0.8
    drift = m.body_xy[-1, 1] - m.body_xy[0, 1]
    assert abs(drift) > 20                                          # diagonal across the belt
    assert len(m.flicks) >= 3


def test_paws_stay_below_the_body_and_move_plausibly(motion):
    step = np.linalg.norm(np.diff(motion.paws, axis=0), axis=-1)
    assert np.percentile(step, 99) < 6.0                            # mm per frame at 250 Hz
    assert step.max() < 12.0
    rel = motion.paws[..., :2] - motion.body_xy[:, None]
    assert np.abs(rel[..., 1]).max() < 30


def test_config_validation():
    with pytest.raises(ValueError):
        GaitConfig(speed_range=(0.0, 100.0))
    with pytest.raises(ValueError):
        simulate_motion(np.random.default_rng(0), 0, 250.0)
