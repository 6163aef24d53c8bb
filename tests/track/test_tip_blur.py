"""The tip of a blurred paw with its leg behind it (issue 12, part 2: the 2D bias under 1 px).

Under exposure blur a moving paw's outline is a ramp of pixels mixed with what lies around it: behind
the paw its brown leg, in front of it the belt. A pink-brown mix passes the shade-tolerant pixel test
(it looks like a shaded paw) further out than a pink-belt mix, so the outline reached further back than
forward and its centroid column, the tip's, lay behind the true tip (tuning family brown-blue-blur, seed 1,
detection at the true tip: -0.37 px along travel on every camera-paw; 0 on the same frames rendered
sharp). ``TrackParams.tip_belt_mix`` counts the belt-mixed pixels beside the outline in the column
(labrig.track.mixing) when the paw is blurred: the camera's recorded exposure times the paw's image speed is at
least that many px (labrig.track.detect.paw_blur_px); on a sharp image the count moved right tips
(session 10's held-out check), and a trial that records no exposure is taken as sharp.
"""
from __future__ import annotations

import numpy as np

from labrig.bayer import debayer
from labrig.conventions import PAWS
from labrig.sim.sensor import mosaic
from labrig.track.detect import detect
from labrig.track.mixing import belt_mix
from labrig.track.params import TrackParams
from labrig.track.shade import shade_tolerant
from labrig.track.superpixels import make_superpixels

from .test_tip_shading import PAW, _model

BELT, LEG = (60, 96, 170), (80, 56, 42)


def _blurred(smear: float) -> np.ndarray:
    """A paw (semi-axes 18 x 9 px) centred at (100, 60), its leg rising from its back end (x < 100), on a
    blue belt; the exposure the mean of 5 instants spread over ``smear`` px along x, centred on the frame's;
    RGGB mosaic, debayered."""
    y, x = np.mgrid[0:120, 0:200].astype(float)
    acc = np.zeros((120, 200, 3))
    shifts = np.linspace(-smear / 2, smear / 2, 5)
    for s in shifts:
        img = np.empty((120, 200, 3)); img[:] = BELT
        cx = 100.0 + s
        ax, ay, bx, by = cx - 13.0, 60.0, cx - 40.0, 10.0          # the leg: to the paw's back end, under it
        t = np.clip(((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / ((bx - ax) ** 2 + (by - ay) ** 2), 0.0, 1.0)
        img[np.hypot(x - ax - t * (bx - ax), y - ay - t * (by - ay)) <= 7.0] = LEG
        q = ((x - cx) / 18.0) ** 2 + ((y - 60.0) / 9.0) ** 2
        shade = np.clip(0.6 + 0.4 * np.sqrt(np.clip(1.0 - q, 0.0, 1.0)), 0.0, 1.0)
        paw = q <= 1.0
        img[paw] = np.asarray(PAW, float)[None] * shade[paw][:, None]
        acc += img
    img = (acc / len(shifts)).round().astype(np.uint8)
    return debayer(mosaic(img, "RGGB"), "RGGB")


def _tip(img: np.ndarray, params: TrackParams, blur_px: float = 8.0) -> np.ndarray:
    sp = make_superpixels(params.superpixels)
    got = detect(lambda x0, y0, x1, y1: img[y0:y1, x0:x1], np.array([100.0, 69.0]), (190.0, 0.0, 236.0),
                 (190.0, 0.0, 236.0), params.weights_hind, params=params, superpixels=sp, size=(200, 120),
                 forward=1.0, n_segments=60, appearance=shade_tolerant(_model()), cam=0, blur_px=blur_px)
    assert got is not None and got.n > 0
    return got.uv[0]


def test_the_tip_of_a_blurred_paw_is_not_pulled_toward_its_leg():
    on, off = TrackParams(tip_belt_mix=2.0), TrackParams(tip_belt_mix=None)
    for smear in (6.0, 8.0):                                    # 250 Hz, half a frame's exposure: 12-16 px/frame
        img = _blurred(smear)
        u, v = _tip(img, on, smear)
        assert abs(u - 100.0) <= 0.3 and abs(v - 69.0) <= 1.0, (smear, u, v)
        u_old, _ = _tip(img, off, smear)
        assert u_old <= 99.2, (smear, u_old)                    # without: 1 px behind, toward the leg
        assert _tip(img, on, 1.5)[0] == u_old                   # not blurred by what the camera recorded: as before
    sharp = _blurred(0.0)                                       # no blur: no ramp, the column as before
    assert abs(_tip(sharp, on)[0] - _tip(sharp, off)[0]) <= 0.05


def test_a_belt_like_fur_or_a_shadow_is_no_paw_mix():
    A = shade_tolerant(_model())
    ch = lambda rgb: [np.full((40, 40), float(c), np.float32) for c in rgb]           # noqa: E731
    paw_px = np.zeros((40, 40), bool); paw_px[:20, 0] = paw_px[:20, 39] = True       # paw pixels beside the rows
    assert belt_mix(A, *ch((128, 130, 128)), paw_px) is None    # a grey belt: a paw-grey mix looks like black fur's
    img = np.empty((40, 40, 3), np.float32); img[:] = BELT
    img[:20, :10] = 0.5 * np.asarray(PAW) + 0.5 * np.asarray(BELT)                   # a mix: the paw's
    img[:20, 10:20] = 0.5 * np.asarray(LEG) + 0.5 * np.asarray(BELT)                 # the leg's edge on the belt
    img[:20, 20:30] = 0.6 * np.asarray(BELT)                                          # a shadow on the belt
    img[:20, 30:] = 0.5 * np.asarray((46, 40, 40)) + 0.5 * np.asarray(PAW)           # a paw-black fur mix
    got = belt_mix(A, img[..., 0], img[..., 1], img[..., 2], paw_px)
    assert got is not None
    mix = got.full()
    assert mix[:20, 1:10].all() and not mix[:20, 10:].any() and not mix[20:].any()


def test_the_blur_is_the_recorded_exposure_times_the_paw_image_speed():
    from labrig.config import RigConfig
    from labrig.track.detect import paw_blur_px
    from labrig.track.source import CallableSource, exposure_frames, recorded_exposures

    # what labrig.acquire's recorder stores (the rig config as JSON): each camera's exposure_us
    config = RigConfig().model_dump(mode="json")
    names = [c["name"] for c in config["cameras"]]
    config["cameras"][1]["exposure_us"] = 2000.0
    got = recorded_exposures(config, [*names, "other"])
    assert got == [1000.0, 2000.0, *[1000.0] * (len(names) - 2), None]
    assert recorded_exposures({"imported_from": ["a.avi"]}, names) == [None] * len(names)

    def src(exposure):
        return CallableSource(lambda c, f: None, 2, None, camera_names=["a", "b"], size=(8, 8),
                              exposure_us=exposure, rate_hz=250.0)

    assert exposure_frames(src([2000.0, None])) == [0.5, None]
    assert paw_blur_px(src([2000.0, 2000.0]), 0, (106.0, 58.0), (100.0, 50.0)) == 5.0      # 10 px/frame, half a frame
    assert paw_blur_px(src([2000.0, None]), 1, (106.0, 58.0), (100.0, 50.0)) == 0.0        # not recorded: sharp
    assert paw_blur_px(src(None), 0, (106.0, 58.0), (100.0, 50.0)) == 0.0
    assert paw_blur_px(src([2000.0, 2000.0]), 0, (106.0, 58.0), (np.nan, np.nan)) == 0.0   # no last point


def test_the_tracker_counts_the_belt_mix_only_on_the_blurred_trial(monkeypatch):
    """The exposure goes from the simulator (its blur) through the source to every detection: on a blur family
    the paw-belt mix is looked for, on a sharp one it never is (nor without a recorded exposure, above)."""
    import labrig.track.detect as dm
    from labrig.sim.rig import SimRig
    from labrig.track.pipeline import TrackingSession
    from labrig.track.source import as_source

    calls: list[int] = []
    real = dm.belt_mix
    monkeypatch.setattr(dm, "belt_mix", lambda *a: calls.append(1) or real(*a))

    def looked(family: str) -> int:
        rig = SimRig(seed=1, n_frames=3, family=family)              # tuning families
        src = as_source(rig)
        rows = ["camera,paw,frame,x,y"] + [f"{c + 1},{paw},0,{rig.truth.uv[0, c, p, 0]:.2f},{rig.truth.uv[0, c, p, 1]:.2f}"
                                           for c in range(4) for p, paw in enumerate(PAWS)
                                           if paw.endswith(rig.sides[c])]
        ses = TrackingSession(src, "\n".join(rows) + "\n", params={"tip_belt_mix": 2.0})
        calls.clear()
        for _ in range(2):
            ses.step({})
        return len(calls)

    assert looked("brown-blue-blur") >= 4       # 8 camera-paws at frame 2 (at frame 1 the prediction has no speed yet)
    assert looked("brown-green-trot") == 0                          # sharp: a short exposure
