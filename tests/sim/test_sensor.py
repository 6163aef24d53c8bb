"""Bayer mosaic and sensor noise."""
from __future__ import annotations

import numpy as np
import pytest

from labrig.conventions import BAYER_PATTERNS
from labrig.sim.rig import SimRig
from labrig.sim.sensor import NoiseBank, channel_of, mosaic


@pytest.mark.parametrize("pattern", BAYER_PATTERNS)
def test_mosaic_samples_the_named_channel(pattern):
    rgb = np.zeros((4, 6, 3), np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 10, 20, 30          # R, G, B values tell the channel apart
    raw = mosaic(rgb, pattern)
    want = {"R": 10, "G": 20, "B": 30}
    assert [raw[0, 0], raw[0, 1], raw[1, 0], raw[1, 1]] == [want[ch] for ch in pattern]
    assert raw[2, 4] == raw[0, 0] and raw[3, 5] == raw[1, 1]
    yy, xx = np.mgrid[0:4, 0:6]
    np.testing.assert_array_equal(raw, np.choose(channel_of(pattern, yy, xx), [rgb[..., 0], rgb[..., 1], rgb[..., 2]]))


def test_mosaic_rejects_bad_input():
    with pytest.raises(ValueError):
        mosaic(np.zeros((4, 4, 3), np.uint8), "RGBG")
    with pytest.raises(ValueError):
        mosaic(np.zeros((4, 4), np.uint8), "RGGB")


def test_render_bayer_is_the_mosaic_of_render_rgb_without_noise(quiet_rig):
    for c in (0, 3):
        np.testing.assert_array_equal(quiet_rig.render_bayer(c, 7), mosaic(quiet_rig.render_rgb(c, 7), "RGGB"))


def test_other_pattern_and_noise_statistics(rig, quiet_rig):
    bg = SimRig(seed=0, n_frames=1000, bayer="GBRG", noise=0.0)
    np.testing.assert_array_equal(bg.render_bayer(1, 3), mosaic(bg.render_rgb(1, 3), "GBRG"))
    diff = rig.render_bayer(1, 3).astype(float) - quiet_rig.render_bayer(1, 3)
    mid = (quiet_rig.render_bayer(1, 3) > 10) & (quiet_rig.render_bayer(1, 3) < 245)   # away from saturation
    assert abs(diff[mid].mean()) < 0.1
    assert 1.8 < diff[mid].std() < 2.2                           # sigma = 2 DN


def test_noise_bank_checks_size_and_sigma():
    with pytest.raises(ValueError):
        NoiseBank(np.random.default_rng(0), 16, -1.0)
    nb = NoiseBank(np.random.default_rng(0), 16, 3.0)
    with pytest.raises(ValueError):
        nb.apply(np.zeros((2, 4), np.uint8), 0)


def test_team_debayer_recovers_the_scene(quiet_rig):
    """End to end with labrig.bayer: the mosaic convention matches the debayer's."""
    from labrig.bayer import debayer
    rgb = quiet_rig.render_rgb(0, 50).astype(float)
    back = debayer(quiet_rig.render_bayer(0, 50), "RGGB").astype(float)
    mse = np.mean((rgb - back) ** 2)
    assert 10 * np.log10(255 ** 2 / mse) > 30                     # a swapped R/B gives ~20 dB
    g = rgb[..., 1] > rgb[..., 0] + 60                                # the green belt stays green
    assert (back[g, 1] > back[g, 0] + 30).mean() > 0.95


def test_tracking_a_sim_rig_sees_the_recorded_frames_not_the_clean_scene():
    from labrig.bayer import debayer
    from labrig.sim.rig import SimRig
    from labrig.track.source import as_source
    rig = SimRig(seed=3, n_frames=5, width=256, height=128)
    src = as_source(rig)
    recorded = debayer(rig.render_bayer(1, 2), rig.bayer)
    np.testing.assert_array_equal(rig.render_recorded(1, 2), recorded)
    np.testing.assert_array_equal(src.crop(1, 2, 10, 20, 74, 52), recorded[20:52, 10:74])
    assert np.abs(recorded.astype(int) - rig.render_rgb(1, 2)).mean() > 0.5     # sensor noise is in it
