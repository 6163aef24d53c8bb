"""The tip's row from the colours across the outline's bottom edge (issue 12, part 2: the 2D bias under 1 px).

The tip is the bottom of the paw's outline below its centre (labrig/track/README.md). The lowest pixel that
passes the paw's colour test is not where that outline is: the outline's last row of pixels, mixed with the
belt by the colour filter's interpolation, passes or fails by the paw's contrast with the belt, so a constant
offset below that pixel was right on one belt and off on another (on the tuning families the offset that
zeroed the mean dy was 0.9 to 1.6 px). ``features.outline_edge`` reads the edge from the colours across it
(``TrackParams.tip_edge``, off by default: its fringes on a dark belt, params.py).
"""
from __future__ import annotations

import numpy as np

from labrig.bayer import debayer
from labrig.sim.sensor import mosaic
from labrig.track.detect import detect
from labrig.track.features import outline_edge
from labrig.track.params import TrackParams
from labrig.track.shade import shade_tolerant
from labrig.track.superpixels import make_superpixels

from .test_tip_shading import PAW, _model

BELTS = {"green": (104, 206, 64), "dark": (58, 62, 66), "grey": (128, 130, 128)}
A_PX, B_PX = 16.0, 9.0        # the paw's outline: semi-axes (px)


def _paw_on(belt, cy: float) -> np.ndarray:
    """A recorded frame (RGGB mosaic, debayered) of a paw outline centred at (100, cy), shaded darker toward
    its outline as the simulator's paws are, each pixel the mean of 4 x 4 samples (a camera integrates over
    the pixel); the outline's bottom below its centre is at cy + B_PX."""
    s = (np.arange(4) + 0.5) / 4 - 0.5
    y, x = np.mgrid[0:120, 0:200].astype(float)
    img = np.zeros((120, 200, 3))
    for dy in s:
        for dx in s:
            q = ((x + dx - 100.0) / A_PX) ** 2 + ((y + dy - cy) / B_PX) ** 2
            shade = 0.75 + 0.25 * np.sqrt(np.clip(1.0 - q, 0.0, 1.0))
            img += np.where((q <= 1.0)[..., None], np.asarray(PAW, float) * shade[..., None], np.asarray(belt, float))
    return debayer(mosaic((img / 16).round().astype(np.uint8), "RGGB"), "RGGB")


def _tips(belt, params: TrackParams) -> np.ndarray:
    """dy of the detected tip against the outline's bottom, at 8 positions of the paw over two rows (both rows
    of the colour filter)."""
    sp = make_superpixels(params.superpixels)
    out = []
    for k in range(8):
        cy = 56.0 + k / 4.0
        img = _paw_on(belt, cy)
        got = detect(lambda x0, y0, x1, y1: img[y0:y1, x0:x1], np.array([100.0, cy + B_PX]), (190.0, 0.0, 236.0),
                     (190.0, 0.0, 236.0), params.weights_hind, params=params, superpixels=sp, size=(200, 120),
                     forward=1.0, n_segments=60, appearance=shade_tolerant(_model()), cam=0)
        assert got is not None and got.n > 0
        assert abs(got.uv[0, 0] - 100.0) < 0.5
        out.append(got.uv[0, 1] - (cy + B_PX))
    return np.array(out)


def test_the_tip_read_from_the_edge_is_the_outlines_bottom_on_every_belt():
    mean = {name: _tips(belt, TrackParams(tip_edge=True)).mean() for name, belt in BELTS.items()}
    assert all(abs(m) < 0.25 for m in mean.values()), mean          # the last pixel + 1.4 px: -0.47 on green
    assert max(mean.values()) - min(mean.values()) < 0.2, mean       # ... +0.03 on grey


def test_the_edge_is_read_where_the_colours_change_and_not_without_contrast():
    img = _paw_on(BELTS["green"], 56.5)                # the outline's bottom at row 65.5
    for ybot in (64, 65, 66):                          # wherever the lowest paw pixel was found
        e = outline_edge(img, 100.0, ybot)
        assert e is not None and abs(e - 65.5) < 0.25, (ybot, e)
    pink = np.empty((40, 20, 3), np.uint8); pink[:] = PAW
    pink[20:] = (np.asarray(PAW) * 0.5).astype(np.uint8)         # a darker paw below: same colour, no edge to read
    assert outline_edge(pink, 10.0, 19) is None
    assert outline_edge(img, 100.0, 2) is None and outline_edge(img, 199.6, 64) is None   # at the crop's border
