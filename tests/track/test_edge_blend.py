"""The tip's column where a blurred paw meets a dark leg on one side and a bright belt on the other (issue 12,
part 2: the 2D bias under 1 px).

Blurred outline pixels are blends: blended with a dark leg they pass the shade-tolerant colour test as shaded
paw, blended with a bright belt they fail it, so the outline reached farther out on the leg's side and the tip's
column (the centroid's) moved toward it (tuning brown-blue-blur s1: front paws 0.6-1.0 px behind the tip in every
camera, the leg behind them). labrig.track.paw_region.edge_centre_u weighs the outline's pixels by their paw share.
"""
from __future__ import annotations

import cv2
import numpy as np

from labrig.track.detect import detect
from labrig.track.params import TrackParams
from labrig.track.paw_region import edge_centre_u
from labrig.track.shade import shade_tolerant
from labrig.track.superpixels import make_superpixels

from .test_tip_shading import LEG, PAW, _model

BELT = (200, 205, 200)
S = 8                                    # supersampling of the render
TRUE_U = 100.0 + 0.5 / S                 # the ellipse's centre column (px centres), where its tip is


def _scene(sigma: float, leg: bool) -> np.ndarray:
    """A 65 x 19 px paw at (100, 60) on a bright belt, a dark leg touching its back end (-u), blurred."""
    img = np.empty((120 * S, 200 * S, 3)); img[:] = BELT
    if leg:
        cv2.rectangle(img, (60 * S, 25 * S), (78 * S, 60 * S), LEG, -1)
        cv2.ellipse(img, (74 * S, 55 * S), (10 * S, 9 * S), 0, 0, 360, LEG, -1)
    cv2.ellipse(img, (100 * S + S // 2, 60 * S + S // 2), (32 * S, 9 * S), 0, 0, 360, PAW, -1)
    img = cv2.resize(img, (200, 120), interpolation=cv2.INTER_AREA)
    if sigma:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    return img.round().astype(np.uint8)


def _tip_u(img: np.ndarray, band: int) -> float:
    p = TrackParams(edge_band_px=band)
    got = detect(lambda x0, y0, x1, y1: img[y0:y1, x0:x1], np.array([100.0, 60.0]), (190.0, 0.0, 236.0),
                 (190.0, 0.0, 236.0), p.weights_hind, params=p, superpixels=make_superpixels(p.superpixels),
                 size=(200, 120), forward=1.0, n_segments=60, appearance=shade_tolerant(_model()), cam=0)
    assert got is not None and got.n > 0
    return float(got.uv[0, 0])


def test_a_blurred_paw_beside_a_dark_leg_keeps_its_tip_column():
    img = _scene(1.0, leg=True)
    assert abs(_tip_u(img, 1) - TRUE_U) <= 0.35
    assert _tip_u(img, 0) - TRUE_U < -0.5                 # unweighted: pulled toward the leg


def test_a_paw_on_one_background_all_round_is_left_where_it_was():
    for sigma in (0.0, 1.5):
        img = _scene(sigma, leg=False)
        assert abs(_tip_u(img, 1) - _tip_u(img, 0)) <= 0.1
        assert abs(_tip_u(img, 1) - TRUE_U) <= 0.1


def test_the_paw_share_of_an_outline_pixel():
    """A 2-px wide step, paw 200 left of column 10 and background 0 right of it, column 10 a half blend: the
    weighted centroid column of a region holding columns 0-10 counts column 10 as half paw."""
    rgb = np.zeros((12, 20, 3)); rgb[:, :10] = 200.0; rgb[:, 10] = 100.0
    ys, xs = np.nonzero(np.broadcast_to(np.arange(20) <= 10, (12, 20)))
    u = edge_centre_u(rgb, ys.astype(np.int64), xs.astype(np.int64), 1, 3, 30.0)
    expect = (12 * sum(range(10)) + 12 * 0.5 * 10) / (12 * 10 + 12 * 0.5)
    assert abs(u - expect) < 1e-6
    assert abs(edge_centre_u(rgb, ys.astype(np.int64), xs.astype(np.int64), 1, 3, 400.0) - 5.0) < 1e-6  # too faint (346)
