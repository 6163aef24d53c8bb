"""Images are deterministic in (seed, camera, frame)."""
from __future__ import annotations

import numpy as np
import pytest

from labrig.errors import ConfigError
from labrig.sim.rig import SimRig


def test_same_seed_same_images_in_any_order(rig):
    other = SimRig(seed=0, n_frames=1000)
    a = [rig.render_bayer(2, f) for f in (40, 10)]
    b = [other.render_bayer(2, f) for f in (10, 40)][::-1]
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(rig.render_calibration(0), other.render_calibration(0))
    np.testing.assert_array_equal(rig.truth.uv, other.truth.uv)


def test_frames_cameras_and_seeds_differ(rig):
    a = rig.render_bayer(0, 10)
    assert not np.array_equal(a, rig.render_bayer(0, 11))
    assert not np.array_equal(a, rig.render_bayer(1, 10))
    s1 = SimRig(seed=1, n_frames=1000)
    assert not np.allclose(s1.truth.xyz, rig.truth.xyz)


def test_bad_arguments_raise_config_errors(rig):
    with pytest.raises(ConfigError):
        rig.render_rgb(4, 0)
    with pytest.raises(ConfigError):
        rig.render_bayer(0, 1000)
    with pytest.raises(ConfigError):
        SimRig(bayer="XYZW")
    with pytest.raises(ConfigError):
        SimRig(n_frames=0)
    with pytest.raises(ConfigError):
        SimRig(width=2047)
    for bad in (dict(seed=-1), dict(seed=1.5), dict(noise=float("nan")), dict(rate_hz=float("inf")),
                dict(width=0), dict(height=-2)):
        with pytest.raises(ConfigError, match="simulated rig"):   # was a numpy ValueError traceback
            SimRig(n_frames=2, **bad)
    assert rig.render_rgb("cam2", 0).shape == (700, 2048, 3)


def test_motion_blur_changes_only_the_animal(quiet_rig):
    blur = SimRig(seed=0, n_frames=1000, noise=0.0, motion_blur=True)
    sharp_img = quiet_rig.render_rgb(0, 300)
    blur_img = blur.render_rgb(0, 300)
    np.testing.assert_array_equal(blur_img, blur.render_rgb(0, 300))         # deterministic
    diff = np.abs(blur_img.astype(int) - sharp_img).max(axis=2) > 0
    labels = quiet_rig.render_labels(0, 300)
    ys, xs = np.nonzero(labels)
    assert diff.any()
    box = np.zeros_like(diff)
    box[ys.min() - 40:ys.max() + 40, xs.min() - 60:xs.max() + 60] = True
    assert not (diff & ~box).any()                                            # the belt and walls are untouched
    assert diff[labels > 0].mean() < 0.5                                      # most of the animal stays put


def test_short_trials_are_prefixes_of_the_default_trial(rig):
    short = SimRig(seed=0, n_frames=60)
    np.testing.assert_array_equal(short.truth.xyz, rig.truth.xyz[:60])
    np.testing.assert_array_equal(short.truth.visible, rig.truth.visible[:60])
    np.testing.assert_array_equal(short.render_bayer(3, 59), rig.render_bayer(3, 59))
