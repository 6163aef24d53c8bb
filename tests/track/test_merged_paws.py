"""Two touching paws of a side camera (issue 12, the fast band's minor errors).

In a side camera the far side's paw is seen under the body; in a gallop it moves nearly in phase with the
near paw of its girdle, and their blobs touch. The tip of the merged blob (its outline's bottom) was the far
paw's when the near paw lifted (brown-grey-gallop seeds 1 and 3, tuning: cam1's hind paw 15-25 px off at every
swing's start): a tracked far paw's projected tip now keeps its pixels out of the near paw's outline.
"""
from __future__ import annotations

import cv2
import numpy as np

from labrig.track.detect import detect
from labrig.track.params import TrackParams
from labrig.track.superpixels import make_superpixels

from .test_tip_shading import BELT, PAW, _model

NEAR, FAR = (112, 52), (78, 60)          # paw centres; the near paw is lifted (its tip 8 px higher)


def _touching_paws() -> np.ndarray:
    img = np.empty((120, 200, 3), np.uint8); img[:] = BELT
    for c in (NEAR, FAR):
        cv2.ellipse(img, c, (20, 9), 0, 0, 360, PAW, -1)
    return img


def _tip(avoid):
    img = _touching_paws()
    crop = lambda x0, y0, x1, y1: img[y0:y1, x0:x1]                                # noqa: E731
    p = TrackParams()
    got = detect(crop, np.array([112.0, 56.0]), (190.0, 0.0, 236.0), (190.0, 0.0, 236.0), p.weights_hind,
                 params=p, superpixels=make_superpixels(p.superpixels), size=(200, 120), forward=1.0,
                 n_segments=60, appearance=_model(), cam=0, avoid=avoid)
    assert got is not None and got.n > 0
    return got.uv[0]


def test_the_far_paws_pixels_are_kept_out_of_a_touching_near_paws_tip():
    u, v = _tip(np.array([[78.0, 69.0]]))
    assert abs(u - NEAR[0]) <= 3.0 and abs(v - (NEAR[1] + 9.0)) <= 2.0
    u, v = _tip(None)                                     # not told of the far paw: a point between the two
    assert np.hypot(u - NEAR[0], v - NEAR[1] - 9.0) > 8.0


def test_a_near_paw_under_the_far_paw_keeps_its_own_tip():
    img = np.empty((120, 200, 3), np.uint8); img[:] = BELT
    for c in ((100, 70), (104, 50)):                 # the near paw on the belt, the far one above it (under the belly)
        cv2.ellipse(img, c, (20, 9), 0, 0, 360, PAW, -1)
    crop = lambda x0, y0, x1, y1: img[y0:y1, x0:x1]                                # noqa: E731
    p = TrackParams()
    got = detect(crop, np.array([100.0, 72.0]), (190.0, 0.0, 236.0), (190.0, 0.0, 236.0), p.weights_hind,
                 params=p, superpixels=make_superpixels(p.superpixels), size=(200, 120), forward=1.0,
                 n_segments=60, appearance=_model(), cam=0, avoid=np.array([[104.0, 59.0]]))
    assert got is not None and got.n > 0
    assert abs(got.uv[0][0] - 100.0) <= 3.0 and abs(got.uv[0][1] - 80.0) <= 2.0


def _avoids(params, monkeypatch):
    from labrig.track import tracker as tr
    from labrig.track.pipeline import TrackingSession

    from .synth import SynthRig
    seen = []

    def spy(*args, **kw):
        seen.append(kw.get("avoid"))
        return detect(*args, **kw)
    monkeypatch.setattr(tr, "detect", spy)
    rig = SynthRig(n_frames=3)
    ses = TrackingSession(rig, rig.init_csv(), method="full", params=params)
    ses.step({})
    return seen


def test_the_tracker_gives_detection_the_far_paws_tips_when_far_split_is_on(monkeypatch):
    on = _avoids({"far_split": True}, monkeypatch)
    assert on and all(a is not None and a.shape == (2, 2) for a in on)      # the other side's two paws
    assert all(a is None for a in _avoids({"far_split": False}, monkeypatch))


def test_a_far_tip_beyond_a_paw_length_does_not_cut_the_candidate():
    from labrig.track.detect import _near
    from labrig.track.features import SuperpixelStats
    z = np.zeros(1)
    st = SuperpixelStats(count=z, g=z, h=z, r=z, u=np.array([100.0]), v=np.array([50.0]), vmax=z)
    got = _near(np.array([[130.0, 50.0], [160.0, 50.0]]), st, 0, 40.0)
    assert got is not None and got.tolist() == [[130.0, 50.0]]
    assert _near(np.array([[160.0, 50.0]]), st, 0, 40.0) is None


def test_the_demo_trials_hind_paw_is_not_cut_by_a_far_paw_43_px_away():
    """labrig demo's trial (held-out agouti-grey-walk seed 1): at frame 82 the right hind paw's projected tip,
    43 px from the left hind paw, cut the left cameras' hind-paw outline; its tip moved 6.6 px, the prediction
    flew ahead and the paw was lost for frames 83-108 (2 major errors). Not so with the cut limited to a paw's
    length around the candidate."""
    from labrig.sim.rig import SimRig
    from labrig.track.pipeline import TrackingSession
    from labrig.track.source import as_source
    from labrig.conventions import PAWS
    rig = SimRig(seed=1, n_frames=92, family="agouti-grey-walk")
    t = rig.truth
    rows = ["camera,paw,frame,x,y"] + [f"{c + 1},{paw},0,{t.uv[0, c, p, 0]:.2f},{t.uv[0, c, p, 1]:.2f}"
                                       for c in range(4) for p, paw in enumerate(PAWS) if paw.endswith(rig.sides[c])]
    ses = TrackingSession(as_source(rig), "\n".join(rows) + "\n", method="full")
    for _ in range(ses.next_frame, 92):
        ses.step({})
    run = ses.finish()
    err = np.linalg.norm(run.xy[80:92, 2:, 3] - t.uv[80:92, 2:, 3], axis=-1)
    assert np.all(err <= 15.0), np.round(err, 1)


def test_a_far_tip_beside_a_paws_back_takes_less_of_it():
    """A near paw not merged with the far one, the far tip beside its back (the far paw hidden behind a leg)
    and its chosen superpixel its front half: split at the far tip against that superpixel's centre, the back
    lost its pixels and the tip moved 2.6 px forward (tuning brown-grey-gallop seed 1, cam3's front paw, +1.2 px
    along travel on 99 of 261 frames); against the paw's centre, with the far paw's centre above its tip, 1.4."""
    from labrig.track import features as ft
    from labrig.track.detect import _split_tip
    H, W = 120, 200
    paw = np.zeros((H, W), np.uint8)
    cv2.ellipse(paw, (112, 60), (20, 9), 0, 0, 360, 1, -1)
    paw = paw.astype(bool)
    cols = np.arange(W)[None, :]
    labels = np.zeros((H, W), np.int32)
    labels[paw & (cols >= 118)] = 1; labels[paw & (cols < 118)] = 2          # the front superpixel, the back
    z = np.zeros((H, W), np.float32)
    st = ft.superpixel_stats(labels, z, z, z)
    kw = dict(hue_tol=12.0, radius=40.0, kind="tip", tip_offset=0.0, member=np.array([False, True, True]),
              recentre=True)
    u, v = _split_tip(labels, st, 1, 0, 0, paw, np.array([[86.0, 60.0]]), kw)
    assert abs(u - 112.0) < 1.6 and v == 69.0, (u, v)
