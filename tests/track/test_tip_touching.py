"""The tip of a paw touching another paw (issue 12, part 2: the 2D bias under 1 px).

A front and a hind paw touching in a camera (type II), or a paw of the other side behind, are one region
of paw pixels; the tip (the bottom of the outline under the centroid) lay between the two paws, 2-13 px
along the belt toward the other one (tuning family agouti-green-gallop seed 1, the main part of its dx
bias). ``TrackParams.tip_split`` splits the region before the tip is taken.
"""
from __future__ import annotations

import numpy as np

from labrig.bayer import debayer
from labrig.sim.sensor import mosaic
from labrig.track.detect import detect
from labrig.track.params import TrackParams
from labrig.track.shade import shade_tolerant
from labrig.track.superpixels import make_superpixels

from .test_tip_shading import PAW, _model

BELT = (104, 206, 64)


def _frame(other: tuple[float, float] | None) -> np.ndarray:
    """A paw (semi-axes 18 x 9 px) centred at (100, 60) and maybe another one (16 x 8 px) centred at
    ``other``, on a belt: RGGB mosaic, debayered."""
    y, x = np.mgrid[0:120, 0:200].astype(float)
    img = np.empty((120, 200, 3)); img[:] = BELT
    for (cx, cy), (a, b) in [((100.0, 60.0), (18.0, 9.0))] + ([(other, (16.0, 8.0))] if other else []):
        q = ((x - cx) / a) ** 2 + ((y - cy) / b) ** 2
        img[q <= 1.0] = np.asarray(PAW, float) * 0.95
    return debayer(mosaic(img.round().astype(np.uint8), "RGGB"), "RGGB")


def _tip(img: np.ndarray, params: TrackParams) -> np.ndarray:
    sp = make_superpixels(params.superpixels)
    got = detect(lambda x0, y0, x1, y1: img[y0:y1, x0:x1], np.array([100.0, 69.0]), (190.0, 0.0, 236.0),
                 (190.0, 0.0, 236.0), params.weights_hind, params=params, superpixels=sp, size=(200, 120),
                 forward=1.0, n_segments=60, appearance=shade_tolerant(_model()), cam=0)
    assert got is not None and got.n > 0
    return got.uv[0]


def test_the_tip_of_a_paw_touching_another_is_under_its_own_centre():
    on, off = TrackParams(tip_split=True), TrackParams(tip_split=False)
    alone = _frame(None)
    for p in (on, off):                                         # alone, both the same
        u, v = _tip(alone, p)
        assert abs(u - 100.0) < 0.6 and abs(v - 69.0) < 1.0
    for other in ((126.0, 50.0), (74.0, 50.0), (132.0, 58.0)):  # another paw touching it, at one end
        img = _frame(other)
        u, _ = _tip(img, on)
        assert abs(u - 100.0) < 1.0, (other, u)
        u_old, _ = _tip(img, off)
        assert abs(u_old - 100.0) > 5.0, (other, u_old)         # without: pulled 9-14 px toward the other paw
