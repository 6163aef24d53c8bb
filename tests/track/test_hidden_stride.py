"""A paw hidden in both cameras is predicted from its own last stride (labrig.track.stride, session 10).

Found on the tuning family brown-grey-gallop (seeds 1, 3): the left front paw hides behind the body
mid-swing at every stride; the stride template fitted to its (exact) track before the hiding put it
10-40 px off over the next frames, ahead of it onto the far front paw's blob, which was then taken.
"""
import numpy as np

from labrig.track.stride import stride_repeat


def test_a_repeating_track_is_predicted_where_it_was_one_stride_before_plus_its_drift():
    t = np.arange(100.0)
    step = np.where((t % 23) < 9, 12.0, -5.0)                   # a swing and a stance, period 23, no sine
    uv = np.column_stack([np.cumsum(step) + 0.2 * t, 300 + 8 * ((t % 23) < 9)])
    got = stride_repeat(uv[:70], 12, 2.0)
    assert got is not None and got.period == 23
    assert np.allclose(got.predict(np.arange(1, 30)), uv[70:99], atol=1e-6)
    rng = np.random.default_rng(0)
    assert stride_repeat(np.cumsum(rng.normal(0, 5, (70, 2)), axis=0), 12, 2.0) is None   # no stride


def test_a_stride_whose_hidden_phase_did_not_repeat_the_one_before_is_not_copied_forward():
    t = np.arange(100.0)
    uv = np.column_stack([300 + 40 * np.sin(2 * np.pi * t / 25), 200 + 5 * np.cos(2 * np.pi * t / 25)])
    uv[72:78, 0] += 30.0                # one stride before frames 97-102, the track was on something else
    assert stride_repeat(uv[:97], 12, 2.0) is not None
    assert stride_repeat(uv[:97], 12, 2.0, horizon=10) is None
    assert stride_repeat(uv[:70], 12, 2.0, horizon=10) is not None      # frames 70-79 do not need them
    assert stride_repeat(uv[:40], 12, 2.0, horizon=10) is None          # not two strides of history


def test_the_hidden_gallop_front_paw_follows_its_own_stride_not_the_template():
    from labrig.track.params import TrackParams

    from .hidden import hidden_swing
    h = hidden_swing("brown-grey-gallop", 1, 130, 2, 118, with_3d=False)   # a tuning family; front left from 118
    truth, paw, hide, cams, run = h.truth, h.paw, h.hide, h.cams, h.run

    def worst(params):
        guide, kf, lateral = h.predictors(params)
        err = []
        for k in range(1, 7):
            centre = {(c, paw): truth.uv[hide - 1, c, paw] for c in cams}
            guide.hidden(run, hide - 1 + k, cams, paw, k, kf, lateral, {paw: kf.position}, centre)
            err += [float(np.hypot(*(centre[c, paw] - truth.uv[hide - 1 + k, c, paw]))) for c in cams]
        return max(err)
    assert worst(TrackParams()) < 2.0
    assert worst(TrackParams(hidden_stride_rms=None)) > 15.0            # the template alone


def _rivals_seen(monkeypatch, params):
    from labrig.track.pipeline import TrackingSession

    from .synth import SynthRig
    rig = SynthRig(n_frames=4)
    tr = TrackingSession(rig, rig.init_csv(), method="full", params=params)._tr
    n, far_at = 1, np.array([11.0, 22.0, 3.0])
    tr.run.xyz[n, 0] = far_at                          # front right, resolved at frame n in the right cameras
    tr.coasting[0] = 0
    seen = []
    monkeypatch.setattr(tr.sides, "choose", lambda cams, paw, cands, ctx, colliding, exclude=(): seen.append(ctx))
    monkeypatch.setattr(tr.sides, "_resolve3d", lambda *a: None)
    pred3 = {q: np.full(3, 100.0 + q) for q in range(4)}          # the filters' predictions
    cams = tr.pairs["left"]
    tr.sides.choose_and_resolve(n, "left", cams, 2, 3, {}, {}, pred3, {c: False for c in cams}, {})
    return seen[0].other_side, far_at


def test_a_side_is_judged_against_the_other_sides_paw_where_it_was_resolved_not_predicted(monkeypatch):
    got, far_at = _rivals_seen(monkeypatch, {})
    assert np.allclose(got, far_at)                    # the left front paw's type III rival: the front right
    got, _ = _rivals_seen(monkeypatch, {"rivals_resolved": False})
    assert np.allclose(got, 100.0)
