"""Smoothing of finished 2D tracks: exact on smooth motion, halves a one-frame jump, never touches clicks."""
import numpy as np
import pytest

from labrig.track.smooth import smooth_tracks
from labrig.store.tracks import STATUS

S = STATUS


def _one(u, status):
    F = len(u)
    xy = np.zeros((F, 1, 1, 2)); xy[:, 0, 0, 0] = u; xy[:, 0, 0, 1] = 0.5 * u
    st = np.full((F, 1, 1), S["detected"], np.uint8); st[:, 0, 0] = status
    return xy, st


def test_a_quadratic_swing_is_kept_exactly_and_a_one_frame_jump_is_halved():
    t = np.arange(30.0)
    u = 0.4 * t ** 2 + 3 * t                                  # accelerating paw: no lag
    xy, st = _one(u, [S["detected"]] * 30)
    smooth_tracks(xy, st, 5)
    assert np.allclose(xy[:, 0, 0, 0], u, atol=1e-6)
    jumped = u.copy(); jumped[12] += 16.0                     # a merged blob for one frame
    xy, st = _one(jumped, [S["detected"]] * 30)
    smooth_tracks(xy, st, 5)
    assert abs(xy[12, 0, 0, 0] - u[12]) < 9.0
    assert np.abs(xy[:, 0, 0, 0] - u).max() < 9.0


def test_clicks_remapped_and_short_runs_are_left_alone():
    rng = np.random.default_rng(0)
    u = np.arange(20.0) * 5 + rng.normal(0, 2, 20)
    status = [S["detected"]] * 20
    status[6] = S["corrected"]; status[15] = S["remapped"]
    xy, st = _one(u, status)
    changed = smooth_tracks(xy, st, 5)
    assert xy[6, 0, 0, 0] == u[6] and xy[15, 0, 0, 0] == u[15]
    assert not changed[[6, 15], 0, 0].any()
    assert changed[7:15, 0, 0].all()                          # 8 frames between them: smoothed
    assert not changed[16:, 0, 0].any()                       # 4 frames after the remapped one: too short
    assert np.array_equal(xy[16:, 0, 0, 0], u[16:])
    assert smooth_tracks(xy, st, 0).sum() == 0                # off
    with pytest.raises(ValueError):
        smooth_tracks(xy, st, 4)


def test_the_smoothing_window_parameter_is_checked():
    from labrig.errors import TrackingError
    from labrig.track.params import TrackParams
    assert TrackParams().smooth_window == 5 and TrackParams(smooth_window=0).smooth_window == 0
    with pytest.raises(TrackingError, match="smooth_window"):
        TrackParams(smooth_window=4)


def test_a_kink_at_lift_off_keeps_its_points_and_jitter_and_jumps_are_still_mended():
    t = np.arange(30.0)
    u = np.where(t < 12, 100.0 - 2 * t, 76.0 + 10 * (t - 12))     # stance at the belt's speed, then a swing
    xy, st = _one(u, [S["detected"]] * 30)
    smooth_tracks(xy, st, 5)
    assert np.abs(xy[:, 0, 0, 0] - u).max() > 1.5                 # the quadratic cuts the corner
    xy, st = _one(u, [S["detected"]] * 30)
    smooth_tracks(xy, st, 5, keep=(1.0, 4.0))
    assert np.abs(xy[:, 0, 0, 0] - u).max() <= 1.0 * np.sqrt(1.25) + 1e-9
    jumped = u.copy(); jumped[20] += 16.0                         # a one-frame jump is still halved
    xy, st = _one(jumped, [S["detected"]] * 30)
    smooth_tracks(xy, st, 5, keep=(1.0, 4.0))
    assert abs(xy[20, 0, 0, 0] - u[20]) < 9.0
    rng = np.random.default_rng(1)
    noisy = u + rng.normal(0, 0.3, 30)                            # jitter is still smoothed
    xy, st = _one(noisy, [S["detected"]] * 30)
    changed = smooth_tracks(xy, st, 5, keep=(1.0, 4.0))
    assert changed[:8, 0, 0].all() and changed[16:, 0, 0].all()


def test_the_kept_band_parameter_is_checked():
    from labrig.errors import TrackingError
    from labrig.track.params import TrackParams
    assert TrackParams().smooth_keep_px == (1.0, 4.0)
    assert TrackParams(smooth_keep_px=[0.5, 3]).smooth_keep_px == (0.5, 3.0)
    assert TrackParams(smooth_keep_px=None).smooth_keep_px is None
    with pytest.raises(TrackingError, match="smooth_keep_px"):
        TrackParams(smooth_keep_px=(4.0, 1.0))
