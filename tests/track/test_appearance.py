"""The paw's colour model is learned per trial from the init clicks (issue 12, part 4)."""
from __future__ import annotations

import cv2
import numpy as np

from labrig.track.pipeline import track_trial

from .synth import SynthRig

# A belt close to the paw's hue (a reddish rubber belt): within the fixed hue_tol / red_tol /
# green_tol of the paw's colour and within tip_hue_tol of its hue, so the constants take the belt
# for paw; the paw's learned colour distribution is far from the belt's pixels.
PINKISH_BELT = (180, 110, 150)


def _errors(rig, run):
    own = [(c, p) for c in range(4) for p in range(4) if (p < 2) == (rig.sides[c] == "right")]
    e = np.array([np.hypot(*(run.xy[1:, c, p] - rig.uv[1:, c, p]).T) for c, p in own])
    return np.where(np.isfinite(e), e, 1e6)


def test_a_paw_on_a_belt_of_its_own_hue_is_tracked_with_the_learned_appearance_only():
    rig = SynthRig(n_frames=25, belt=PINKISH_BELT)
    learned = track_trial(rig, rig.init_csv(), method="slic3d")
    e = _errors(rig, learned)
    assert np.median(e) < 2.0 and e.max() < 5.0
    a = learned.params["appearance_model"]
    assert a["separation"] > 0.95                      # paw and belt pixels told apart at its threshold
    fixed = track_trial(rig, rig.init_csv(), method="slic3d", params={"appearance": "fixed"})
    assert np.median(_errors(rig, fixed)) > 15.0       # the constants follow the belt


def test_the_learned_model_is_stored_and_a_resumed_run_uses_it():
    rig = SynthRig(n_frames=14, belt=PINKISH_BELT)
    first = track_trial(rig, rig.init_csv(), method="slic3d", last_frame=7)
    assert first.params["appearance_model"] is not None
    resumed = track_trial(rig, None, method="slic3d", from_run=first, from_frame=8)
    assert resumed.params["appearance_model"] == first.params["appearance_model"]
    assert np.median(_errors(rig, resumed)[:, 7:]) < 2.0
    # a re-track takes the stored run's parameters (its keys that are TrackParams fields): the model is not one
    import dataclasses

    from labrig.track.params import TrackParams
    names = {f.name for f in dataclasses.fields(TrackParams)}
    assert TrackParams.from_dict({k: v for k, v in first.params.items() if k in names}).appearance == "learned"


def test_the_fusion_scales_colour_features_by_the_learned_spread():
    from labrig.track.fusion import normalise
    F = np.array([[0.0, 0, 1, 0, 2, 0, 5, 1], [4.0, 0, 10, 0, 40, 0, 9, 3]])
    N = normalise(F, (3.0, 3.0, 3.0, 3.0, 30.0, 30.0, np.nan, np.nan))
    assert np.allclose(N[:, 0], [0.0, 1.0]) and np.allclose(N[:, 2], [1 / 3, 1.0]) and np.allclose(N[:, 4], [2 / 30, 1.0])
    assert np.allclose(N[:, 6], [0.0, 1.0])                      # distances stay min-max
    assert np.allclose(normalise(F)[:, 2], [0.0, 1.0])           # the paper's min-max without scales


def test_the_tip_of_a_long_paw_chosen_at_its_rear_end_is_under_its_centre():
    """Part 2's hind-paw bias: the hind weights favour the rear superpixel; a blob cut to a fixed
    radius around it lost the paw's front end and the tip moved back (~2 px on the simulator)."""
    import cv2

    from labrig.track import features as ft
    from labrig.track.superpixels import NumbaSlic
    img = np.zeros((60, 120, 3), np.uint8); img[:] = (70, 190, 60)
    cv2.ellipse(img, (60, 30), (32, 9), 0, 0, 360, (235, 110, 170), -1)
    labels = NumbaSlic().segment(img, 60)
    g, h, r = ft.channels(img, 3)
    st = ft.superpixel_stats(labels, g, h, r)
    pink = (st.r - st.g) > 60
    k = int(np.flatnonzero(pink)[np.argmin(st.u[pink])])         # the rearmost paw superpixel
    pixels = (r - g) > 60
    u_old, _ = ft.paw_point(labels, st, k, 0, 0, radius=30.0, pixels=pixels)
    u_new, v_new = ft.paw_point(labels, st, k, 0, 0, radius=66.0, member=pink, recentre=True, pixels=pixels)
    assert abs(u_new - 60) <= 1.0 and abs(v_new - 40) <= 1.0
    assert u_old < 58.0                                          # the fixed cut: pulled toward k


def test_pale_fur_whose_mean_is_near_a_pale_paw_is_no_candidate():
    """White fur next to pale paws (white-blue-trot, the worst held-out family): a superpixel of fur whose
    mean colour is within the learned superpixel_max of the paw's model, while none of its pixels is
    within pixel_max, was taken for the paw hidden behind the body (detected on the body, 20-40 px above
    the paw). With paw_share_min a candidate needs that share of paw-coloured pixels; the paw stays one."""
    from labrig.track import appearance as ap
    from labrig.track.detect import detect
    from labrig.track.params import TrackParams
    from labrig.track.superpixels import make_superpixels
    paw, fur, belt = (244, 200, 200), (226, 216, 208), (60, 96, 170)
    mu = ap.colour_space(*[np.array([float(v)]) for v in paw])[0]
    icov = np.eye(3) / 16.0                                      # 4 DN per axis
    A = ap.Appearance(tuple(mu), tuple(tuple(r) for r in icov), 4.0, 9.0, {0: 24.0}, 0.99, (4.0, 2.0, 4.0))
    d_fur = float(A.distance(*[np.array([float(v)]) for v in fur])[0])
    assert A.pixel_max < d_fur <= A.superpixel_max              # the fur's mean passes the superpixel gate
    img = np.empty((120, 200, 3), np.uint8); img[:] = belt
    img[:50, :] = fur                                            # the body above the window's centre
    crop = lambda x0, y0, x1, y1: img[y0:y1, x0:x1]              # noqa: E731
    centre = np.array([100.0, 60.0])
    sp = make_superpixels(TrackParams().superpixels)

    def cands(share, image=None):
        p = TrackParams(paw_share_min=share)
        fn = crop if image is None else (lambda x0, y0, x1, y1: image[y0:y1, x0:x1])
        return detect(fn, centre, (200.0, 0.0, 244.0), (200.0, 0.0, 244.0), p.weights_front, params=p,
                      superpixels=sp, size=(200, 120), forward=1.0, n_segments=60, appearance=A)
    assert cands(0.0).n > 0 and np.all(cands(0.0).uv[:, 1] < 52)  # the paw hidden: the fur is taken for it
    assert cands(0.3).n == 0                                       # ... not any more
    with_paw = img.copy()
    cv2.ellipse(with_paw, (100, 70), (12, 6), 0, 0, 360, paw, -1)
    got = cands(0.3, with_paw)
    assert got.n > 0 and abs(got.uv[0][0] - 100) < 6 and abs(got.uv[0][1] - 77) < 3   # the paw's tip


def test_the_model_is_learned_again_from_the_first_confident_frames():
    """Part 4: "from the init clicks and the first confident frames": with appearance_update_at=K the model
    is learned again at frame first+K from the clicks plus confident detections (both cameras detected,
    reprojection <= 1.5 px), and tracking goes on with it."""
    rig = SynthRig(n_frames=20, belt=PINKISH_BELT)
    clicks_only = track_trial(rig, rig.init_csv(), method="slic3d")
    updated = track_trial(rig, rig.init_csv(), method="slic3d", params={"appearance_update_at": 6})
    n_clicks = clicks_only.params["appearance_model"]["n_samples"]
    assert 0 < n_clicks <= 8
    assert updated.params["appearance_model"]["n_samples"] > n_clicks
    assert np.median(_errors(rig, updated)) < 2.0
