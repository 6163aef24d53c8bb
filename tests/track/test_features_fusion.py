import cv2
import numpy as np
import pytest

from labrig.errors import TrackingError
from labrig.track import features as ft
from labrig.track.fusion import WEIGHTS_F, WEIGHTS_H, adjust_weights, best_candidates, fuse, normalise


def test_stats_match_a_loop():
    rng = np.random.default_rng(1)
    labels = rng.integers(0, 7, (20, 30)).astype(np.int32)
    g, r = rng.uniform(0, 255, (2, 20, 30)).astype(np.float32)
    h = rng.uniform(0, 40, (20, 30)).astype(np.float32)
    st = ft.superpixel_stats(labels, g, h, r, x0=100, y0=50)
    for k in range(7):
        m = labels == k
        ys, xs = np.nonzero(m)
        assert st.g[k] == pytest.approx(g[m].mean(), rel=1e-5)
        assert st.r[k] == pytest.approx(r[m].mean(), rel=1e-5)
        assert st.u[k] == pytest.approx(xs.mean() + 100)
        assert st.v[k] == pytest.approx(ys.mean() + 50)
        assert st.vmax[k] == ys.max() + 50


def test_hue_mean_is_circular():
    labels = np.zeros((2, 2), np.int32)
    h = np.array([[178, 178], [2, 2]], np.float32)
    st = ft.superpixel_stats(labels, h * 0, h, h * 0)
    assert ft.hue_diff(st.h[0], 0.0) < 0.5          # linear mean would say 90
    assert ft.hue_diff(175, 5) == pytest.approx(10)


def test_eq3_features_values():
    st = ft.SuperpixelStats(count=np.array([4.0, 4.0]), g=np.array([10.0, 100.0]), h=np.array([170.0, 60.0]),
                            r=np.array([200.0, 50.0]), u=np.array([5.0, 20.0]), v=np.array([5.0, 5.0]),
                            vmax=np.array([8.0, 6.0]))
    F = ft.eq3_features(st, ref0=(12, 172, 190), prev=(20, 168, 210), corner=(0, 10), predicted=(5, 8))
    assert F.shape == (2, 8)
    assert F[0, :6].tolist() == pytest.approx([2, 10, 2, 2, 10, 10])
    assert F[0, 6] == pytest.approx(np.hypot(5, 2)) and F[0, 7] == 0


def test_paw_point_centre_and_tip_of_a_disc():
    img = np.zeros((60, 80, 3), np.uint8); img[:] = (70, 190, 60)
    cv2.circle(img, (40, 30), 8, (235, 110, 170), -1)
    from labrig.track.superpixels import NumbaSlic
    labels = NumbaSlic().segment(img, 40)
    g, h, r = ft.channels(img, 3)
    st = ft.superpixel_stats(labels, g, h, r)
    k = int(np.argmax(st.r - st.g))
    u, v = ft.paw_point(labels, st, k, 0, 0, kind="tip")
    assert abs(u - 40) <= 1.5 and abs(v - 38) <= 1.0
    u, v = ft.paw_point(labels, st, k, 0, 0, kind="centre")
    assert abs(u - 40) <= 1.0 and abs(v - 30) <= 1.0
    seen: list = []                                   # the diagnostic: the pixels the tip was taken from, frame px
    tip = ft.paw_point(labels, st, k, 5, 7, kind="tip", outline=seen)
    assert len(seen) == 1 and ft.outline_bottom(*seen[0], 0.5) == pytest.approx(tip)


def test_crop_window_clips_and_rejects():
    assert ft.crop_window((10, 10), (70, 40), (640, 480)) == (0, 0, 81, 51)
    assert ft.crop_window((np.nan, 10), (70, 40), (640, 480)) is None
    assert ft.crop_window((-500, 10), (70, 40), (640, 480)) is None


def test_normalise_guards_constant_features():
    F = np.array([[1.0, 5.0], [3.0, 5.0], [2.0, 5.0]])
    N = normalise(F)
    assert N[:, 0].tolist() == [0.0, 1.0, 0.5] and N[:, 1].tolist() == [0, 0, 0]
    assert np.all(np.isfinite(normalise(np.ones((1, 8)))))


def test_fuse_and_best_candidates():
    F = np.array([[0, 0, 0, 0, 0, 0, 0, 0], [5, 5, 5, 5, 5, 5, 5, 5], [1, 4, 1, 4, 1, 4, 1, 1.0]])
    s = fuse(F, WEIGHTS_F)
    assert s[0] == 0 and s[1] == 1 and 0 < s[2] < 1
    assert best_candidates(s, 2).tolist() == [0, 2]
    with pytest.raises(TrackingError):
        fuse(F, (1, 2, 3))
    with pytest.raises(TrackingError):
        fuse(F, (0,) * 8)


def test_adjust_weights_never_mutates_defaults():
    before_f, before_h = tuple(WEIGHTS_F), tuple(WEIGHTS_H)
    wf = adjust_weights(WEIGHTS_F, front=True)
    wh = adjust_weights(WEIGHTS_H, front=False)
    assert wf == (3, 0, 4, 1, 2, 0, 0, 4) and wh == (2, 0, 6, 1, 2, 0, 2, 4)
    assert WEIGHTS_F == before_f and WEIGHTS_H == before_h
