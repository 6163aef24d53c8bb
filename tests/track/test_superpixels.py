import cv2
import numpy as np
import pytest

from labrig.errors import TrackingError
from labrig.track.superpixels import NumbaSlic, SkimageSlic, make_superpixels


def _disc_image(noise=5.0):
    img = np.zeros((81, 141, 3), np.uint8); img[:] = (70, 190, 60)
    cv2.circle(img, (60, 40), 9, (235, 110, 170), -1)
    rng = np.random.default_rng(0)
    return np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("impl", [NumbaSlic(), SkimageSlic()], ids=["numba", "skimage"])
def test_labels_dense_connected_and_follow_the_disc(impl):
    img = _disc_image()
    labels = impl.segment(img, 120)
    assert labels.shape == img.shape[:2] and labels.dtype == np.int32
    K = labels.max() + 1
    assert set(np.unique(labels)) == set(range(K))
    assert 60 <= K <= 200
    for k in range(K):                        # every superpixel is one 4-connected piece
        n, _ = cv2.connectedComponents((labels == k).astype(np.uint8), connectivity=4)
        assert n == 2, f"label {k} has {n - 1} pieces"
    disc = np.zeros(img.shape[:2], np.uint8); cv2.circle(disc, (60, 40), 9, 1, -1)
    disc = disc.astype(bool)
    # Boundary adherence: superpixels are almost pure disc or pure background.
    impure = 0
    for k in range(K):
        m = labels == k
        frac = disc[m].mean()
        impure += m.sum() * min(frac, 1 - frac)
    assert impure / disc.sum() < 0.25


def test_numba_close_to_reference_count():
    img = _disc_image()
    a = NumbaSlic().segment(img, 147).max() + 1
    b = SkimageSlic().segment(img, 147).max() + 1
    assert abs(a - b) <= 0.35 * b


def test_bad_inputs():
    with pytest.raises(TrackingError):
        NumbaSlic().segment(np.zeros((10, 10), np.uint8), 10)
    with pytest.raises(TrackingError):
        make_superpixels("nope")
