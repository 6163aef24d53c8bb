"""The paw tip under directional light (issue 12, part 2: the 2D bias under 1 px).

A paw lit from one side is darker at the other end; its shaded pixels fell outside the learned
appearance's pixel_max, and the superpixels there were no candidates, so the outline lost that end
and the tip (the bottom of the outline under its centroid) moved toward the light: -1.8 to -4.9 px
in every camera on the tuning family black-green-walk, seed 3 (light from the left at 0.26).
"""
from __future__ import annotations

import cv2
import numpy as np

from labrig.track import appearance as ap
from labrig.track.detect import detect
from labrig.track.params import TrackParams
from labrig.track.shade import ShadeTolerant, shade_tolerant
from labrig.track.superpixels import make_superpixels

PAW, BELT, FUR, LEG = (236, 148, 170), (70, 190, 60), (46, 40, 40), (58, 50, 50)


def _model() -> ap.Appearance:
    """The paw's colour learned from its lit pixels: 5 DN spread in chroma, 15 DN in brightness."""
    mu = ap.colour_space(*[np.array([float(v)]) for v in PAW])[0]
    icov = np.diag([1 / 25.0, 1 / 25.0, 1 / 225.0])
    return ap.Appearance(tuple(mu), tuple(tuple(r) for r in icov), 3.0, 4.5, {0: 64.0}, 0.99, (5.0, 2.0, 5.0))


def _shaded_paw() -> np.ndarray:
    """A 65 x 19 px paw centred at (100, 60) on a belt, its brightness falling from 1 (left) to 0.45 (right)."""
    img = np.empty((120, 200, 3), np.uint8); img[:] = BELT
    mask = np.zeros((120, 200), np.uint8)
    cv2.ellipse(mask, (100, 60), (32, 9), 0, 0, 360, 1, -1)
    shade = np.clip(1.0 - 0.55 * (np.arange(200) - 68) / 64.0, 0.45, 1.0)
    paw = (np.asarray(PAW, float)[None, None] * shade[None, :, None]).round().astype(np.uint8)
    img[mask > 0] = np.broadcast_to(paw, img.shape)[mask > 0]
    return img


def test_the_shade_tolerant_pixel_test_keeps_the_shaded_paw_and_nothing_else():
    base, tol = _model(), shade_tolerant(_model())
    assert isinstance(tol, ShadeTolerant) and tol.to_dict() == base.to_dict()
    px = lambda A, rgb, k=1.0: bool(A.pixels(*[np.array([k * v], np.float32) for v in rgb])[0])  # noqa: E731
    assert px(base, PAW) and px(tol, PAW)
    assert not px(base, PAW, 0.6) and px(tol, PAW, 0.6) and px(tol, PAW, 0.45)   # the paw's shaded side
    assert not px(tol, PAW, 0.3)                                                   # too dark to say
    for other in (BELT, FUR, LEG, (96, 66, 46), (226, 222, 214)):                  # belt, fur, legs stay out
        assert not px(tol, other) and not px(tol, other, 0.6)


def test_the_tip_of_a_paw_lit_from_one_side_is_under_its_centre():
    img = _shaded_paw()
    crop = lambda x0, y0, x1, y1: img[y0:y1, x0:x1]                                # noqa: E731
    sp = make_superpixels(TrackParams().superpixels)
    p = TrackParams()

    def tip(A):
        got = detect(crop, np.array([100.0, 60.0]), (190.0, 0.0, 236.0), (190.0, 0.0, 236.0), p.weights_hind,
                     params=p, superpixels=sp, size=(200, 120), forward=1.0, n_segments=60, appearance=A, cam=0)
        assert got is not None and got.n > 0
        return got.uv[0]
    u, v = tip(shade_tolerant(_model()))
    assert abs(u - 100.0) <= 1.0 and abs(v - 70.0) <= 1.0       # the outline's bottom under the paw's centre
    u_old, _ = tip(_model())
    assert u_old < 97.0                                           # the lit part only: pulled toward the light


def test_the_tracker_detects_with_the_shade_tolerant_model_unless_told_not_to():
    from labrig.track.pipeline import TrackingSession

    from .synth import SynthRig
    rig = SynthRig(n_frames=3)
    on = TrackingSession(rig, rig.init_csv(), method="slic3d")._tr
    assert isinstance(on._detect_appearance(), ShadeTolerant)
    assert on._detect_appearance().to_dict() == on.appearance.to_dict()      # the stored model is the learned one
    off = TrackingSession(rig, rig.init_csv(), method="slic3d", params={"shade_tolerant": False})._tr
    assert type(off._detect_appearance()) is ap.Appearance
