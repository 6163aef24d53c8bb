"""labrig.track.paw_region: the compiled paw region gives the same pixels as the numpy steps it replaced
(written out below as the reference), on random label images, colour sets and starts."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from labrig.track.paw_region import label4, recentred


def _reference(sub, member, k, pixels, start, radius, steps):
    """The numpy version (features.paw_point with recentre, before session 17)."""
    _, comp = cv2.connectedComponents(member[sub].astype(np.uint8), connectivity=4)
    own = comp[sub == k]
    own = own[own > 0]
    if own.size == 0:
        return None
    blob = comp == np.bincount(own).argmax()
    cut = blob & pixels
    if cut.sum() >= 4:
        _, parts = cv2.connectedComponents(pixels.astype(np.uint8), connectivity=4)
        n = int(parts.max()) + 1
        score = np.bincount(parts[cut & (sub == k)], minlength=n) * (int(cut.sum()) + 1) \
            + np.bincount(parts[cut], minlength=n)
        score[0] = 0
        blob = parts == int(np.argmax(score))
    ys, xs = np.nonzero(blob)
    c = np.asarray(start, float)
    for _ in range(steps):
        inside = np.hypot(xs - c[0], ys - c[1]) <= radius
        if not inside.any():
            break
        nc = np.array([xs[inside].mean(), ys[inside].mean()])
        done = np.hypot(*(nc - c)) < 0.25
        c = nc
        if done:
            break
    near = np.hypot(xs - c[0], ys - c[1]) <= 0.6 * radius
    return (ys[near], xs[near]) if near.sum() >= 4 else (ys, xs)


def _scene(rng, H=60, W=80):
    """Superpixel-like labels (blocks of random size), a random colour set and noisy paw-coloured pixels
    with a few blobs."""
    by, bx = rng.integers(3, 9, size=2)
    sub = (np.arange(H)[:, None] // by) * (W // bx + 1) + np.arange(W)[None, :] // bx
    sub = sub.astype(np.int32)
    member = rng.random(int(sub.max()) + 1) < rng.uniform(0.2, 0.7)
    yy, xx = np.mgrid[:H, :W]
    pixels = rng.random((H, W)) < 0.15
    for _ in range(rng.integers(1, 4)):
        cy, cx, r = rng.uniform(0, H), rng.uniform(0, W), rng.uniform(4, 18)
        pixels |= (yy - cy) ** 2 + (xx - cx) ** 2 <= r * r
    k = int(sub[rng.integers(H), rng.integers(W)])
    member[k] = True
    return sub, member, k, pixels


def test_label4_numbers_regions_as_opencv_does():
    rng = np.random.default_rng(3)
    for _ in range(50):
        mask = rng.random((40, 55)) < rng.uniform(0.2, 0.7)
        n_cv, lab_cv = cv2.connectedComponents(mask.astype(np.uint8), connectivity=4)
        lab, n = label4(mask)
        assert n == n_cv - 1
        assert np.array_equal(lab, lab_cv)


@pytest.mark.parametrize("seed", range(6))
def test_recentred_gives_the_numpy_steps_pixels(seed):
    rng = np.random.default_rng(seed)
    checked = 0
    for _ in range(40):
        sub, member, k, pixels = _scene(rng)
        ys0, xs0 = np.nonzero(sub == k)
        start = (float(xs0.mean()), float(ys0.mean()))
        radius = float(rng.uniform(5, 40))
        want = _reference(sub, member, k, pixels, start, radius, 6)
        ys, xs, found = recentred(sub, member, k, pixels, True, start[0], start[1], radius, 6)
        assert found is (want is not None)
        if want is not None:
            assert np.array_equal(ys, want[0]) and np.array_equal(xs, want[1])
            checked += 1
    assert checked > 20
