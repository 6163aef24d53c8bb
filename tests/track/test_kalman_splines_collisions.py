import numpy as np
import pytest

from labrig.geometry.dlt import project
from labrig.errors import TrackingError
from labrig.track import collisions as col
from labrig.track.kalman import KalmanCV
from labrig.track.splines import Template, fit, fit_best
from labrig.track.templates import build_template, load_templates, save_templates

from .synth import SynthRig


def test_kalman_follows_constant_velocity():
    kf = KalmanCV(3, 0.1, 0.5)
    kf.seed([0, 0, 0])
    rng = np.random.default_rng(0)
    for n in range(1, 40):
        kf.predict()
        kf.update(np.array([2.0 * n, -1.0 * n, 0.5]) + rng.normal(0, 0.3, 3))
    assert kf.velocity == pytest.approx([2, -1, 0], abs=0.2)
    assert kf.predict() == pytest.approx([80, -40, 0.5], abs=1.0)
    kf.update([np.nan, 0, 0])             # NaN measurement: ignored, not propagated
    assert np.all(np.isfinite(kf.x))
    with pytest.raises(TrackingError):
        KalmanCV(4, 1, 1)
    with pytest.raises(TrackingError):
        KalmanCV(3, 1, 1).seed([np.nan, 0, 0])


def _template():
    K = 50
    ph = np.arange(K) / K
    u = np.where(ph < 0.6, -ph / 0.6, -1 + (ph - 0.6) / 0.4) * 40
    v = np.where(ph < 0.6, 0, -np.sin((ph - 0.6) / 0.4 * np.pi) * 15)
    return Template(u, v)


def test_template_spline_is_periodic():
    su, sv = _template().splines()
    for s in (su, sv):
        for d in (0, 1, 2):
            assert s(0.0, d) == pytest.approx(s(1.0, d), abs=1e-9)


@pytest.mark.parametrize("f,phi,au,av", [(1.3, 0.2, 1.5, 0.8), (0.8, 0.7, -1.0, 1.2)])
def test_fit_recovers_frequency_shift_and_both_amplitudes(f, phi, au, av):
    T = _template(); su, sv = T.splines()
    t = np.arange(60)
    ph = (phi + f * t / T.K) % 1
    rng = np.random.default_rng(3)
    hu = 300 + au * su(ph) + rng.normal(0, 0.5, t.size)
    hv = 400 + av * sv(ph) + rng.normal(0, 0.5, t.size)
    s = fit(T, hu, hv)
    assert s.f == pytest.approx(f, rel=0.03)
    assert s.a_u == pytest.approx(au, rel=0.05) and s.a_v == pytest.approx(av, rel=0.1)
    # prediction continues the true curve and starts exactly at the last point (no jump)
    assert s.predict(0)[0] == pytest.approx([hu[-1], hv[-1]], abs=1e-6)
    ahead = np.arange(1, 11)
    tp = (phi + f * (59 + ahead) / T.K) % 1
    true = np.column_stack([300 + au * su(tp), 400 + av * sv(tp)])
    assert np.abs(s.predict(ahead) - true).max() < 6.0
    steps = np.diff(s.predict(np.arange(0, 11)), axis=0)
    assert np.abs(steps).max() < 10.0


def test_fit_rejects_bad_history():
    with pytest.raises(TrackingError):
        fit(_template(), np.zeros(5), np.zeros(5))
    with pytest.raises(TrackingError):
        fit(_template(), np.r_[np.zeros(19), np.nan], np.zeros(20))


def test_build_save_load_templates(tmp_path):
    rig = SynthRig(n_frames=200)
    front = build_template(rig.uv[:, 0, 0, 0], rig.uv[:, 0, 0, 1], name="synthetic front")
    hind = build_template(rig.uv[:, 0, 1, 0], rig.uv[:, 0, 1, 1])
    assert front.K == 50 and np.ptp(front.u) > 20 and np.ptp(front.v) > 3
    save_templates(tmp_path / "t.npz", front, hind)
    got = load_templates(tmp_path / "t.npz")
    assert len(got["front"]) == 1
    assert np.allclose(got["front"][0].u, front.u) and got["front"][0].name == "synthetic front"
    assert got["front"][0].period > 0
    with pytest.raises(TrackingError):
        build_template(np.zeros(30), np.zeros(30))
    with pytest.raises(TrackingError):
        load_templates(tmp_path / "missing.npz")


def test_type2_detector_hysteresis():
    d = col.TypeIIDetector(threshold=60, hysteresis=50, start_frame=20)
    assert not d.update(10, (0, 0), (10, 0))          # too early
    assert d.update(20, (0, 0), (50, 0))              # enters below 60
    assert d.update(21, (0, 0), (100, 0))             # stays below 110
    assert not d.update(22, (0, 0), (120, 0))         # leaves above 110
    assert not d.update(23, (0, 0), (70, 0))          # re-enters only below 60


def test_choose_pair_and_ray_point():
    rig = SynthRig(n_frames=2)
    L = rig.calibration.coefs[:2]
    X = np.array([10.0, -12.0, 0.0])
    good = project(L, X)                               # (2, 2)
    wrong_a = good[0] + [40, 25]
    ca = np.array([wrong_a, good[0]]); cb = np.array([good[1], good[1] + [30, -20]])
    ch = col.choose_pair(L, ca, cb, np.array([0.0, 0.1]), np.array([0.0, 0.05]), pred_xyz=X + 1)
    assert (ch.i, ch.j) == (1, 0) and ch.residual < 0.5
    assert ch.xyz == pytest.approx(X, abs=0.2)
    assert col.choose_pair(L, ca[:1], cb[1:], [0], [0], pred_xyz=X, res_max=5) is None
    p = col.ray_point(L[0], good[0], X + [0, 30, 0])
    assert project(L[0], p) == pytest.approx(good[0], abs=1e-6)
    assert col.is_swapped([0, 0, 0], [20, 0, 0]) and not col.is_swapped([20, 0, 0], [0, 0, 0])


def test_templates_file_of_one_template_without_periods_still_loads(tmp_path):
    u = np.sin(np.linspace(0, 2 * np.pi, 40, endpoint=False)) * 30
    v = np.cos(np.linspace(0, 2 * np.pi, 40, endpoint=False)) * 5
    np.savez(tmp_path / "old.npz", front_u=u, front_v=v, hind_u=u, hind_v=v, front_name="f", hind_name="h")
    got = load_templates(tmp_path / "old.npz")
    assert [len(got["front"]), got["front"][0].name, got["front"][0].period] == [1, "f", 0.0]


def _stride(K, duty):
    """u of one stride: stance (slow back) for duty of the cycle, then a fast swing forward."""
    t = np.arange(K) / K
    return np.where(t < duty, -t / duty, -1 + (t - duty) / (1 - duty) * 1.0) * 40.0


def test_fit_best_picks_the_template_whose_stride_shape_matches():
    slow = Template(_stride(50, 0.75), np.zeros(50) - np.r_[np.zeros(38), np.hanning(12)] * 6, name="slow")
    fast = Template(_stride(50, 0.45), np.zeros(50) - np.r_[np.zeros(23), np.hanning(27)] * 6, name="fast")
    n = np.arange(60)
    ph = (n / 24.0) % 1.0                                 # a 24-frame stride with a 0.45 duty factor
    su, sv = fast.splines()
    u, v = 300 + su(ph), 200 + sv(ph)
    assert fit_best([slow, fast], u, v).template.name == "fast"
    assert fit_best(slow, u, v).template.name == "slow"    # a single template is a bank of one
    with pytest.raises(TrackingError):
        fit_best([], u, v)


def test_a_type2_spline_is_re_anchored_by_a_seen_paw_and_dropped_when_contradicted():
    from labrig.track.pipeline import TrackingSession
    from labrig.store.tracks import STATUS
    rig = SynthRig(n_frames=24)
    tr = TrackingSession(rig, rig.init_csv(), method="full", templates=None,
                         params={"spline_follow_px": 20.0})._tr
    T = _template(); su, sv = T.splines()
    t = np.arange(60); ph = (0.2 + 1.1 * t / T.K) % 1
    sf = fit(T, 300 + su(ph), 400 + sv(ph))
    n, end = 10, 7
    tr.guide.type2[0, 0] = (sf, end)
    tr.run.status[n, [0, 1], 0] = STATUS["detected"]
    seen = sf.predict(n - end)[0] + [6.0, -4.0]                      # near the spline: it follows
    tr.run.xy[n, 0, 0] = seen
    tr.guide.follow(tr.run, n, [0, 1], 0, 1)
    sf2, end2 = tr.guide.type2[0, 0]
    assert end2 == n and sf2.predict(0)[0] == pytest.approx(seen, abs=1e-3)
    step_old = sf.predict(n - end + 1)[0] - sf.predict(n - end)[0]
    step_new = sf2.predict(1)[0] - sf2.predict(0)[0]
    assert np.abs(step_new - step_old).max() < 1.0                  # same shape, continued from the paw
    tr.run.xy[n + 1, 0, 0] = sf2.predict(1)[0] + [45.0, 0.0]        # the paw is not where the phase says
    tr.run.status[n + 1, [0, 1], 0] = STATUS["detected"]
    tr.guide.follow(tr.run, n + 1, [0, 1], 0, 1)
    assert (0, 0) not in tr.guide.type2
    assert tr.run.events[-1]["kind"] == "spline_dropped"


def test_the_spline_history_starts_at_the_latest_correction(monkeypatch):
    from labrig.track import spline_guide
    from labrig.track.pipeline import TrackingSession
    from labrig.store.tracks import STATUS
    rig = SynthRig(n_frames=24)
    tr = TrackingSession(rig, rig.init_csv(), method="full")._tr
    seen = []
    real = spline_guide.fit_best
    monkeypatch.setattr(spline_guide, "fit_best", lambda tpl, u, v, **kw: seen.append(len(u)) or real(tpl, u, v, **kw))
    t = np.arange(60.0)
    tr.state.run = tr.run.__class__.empty(60, 4, method="full", camera_names=tr.run.camera_names, labrig_version="t")
    tr.run.xy[:, 0, 0] = np.column_stack([300 + 40 * np.sin(t / 6), 400 + 10 * np.cos(t / 6)])
    tr.run.status[:, 0, 0] = STATUS["detected"]
    tr.guide.fit_history(tr.run, 0, 0, 60, 100.0)
    tr.run.status[35, 0, 0] = STATUS["corrected"]                 # the paw was lost before frame 35
    tr.guide.fit_history(tr.run, 0, 0, 60, 100.0)
    tr.run.status[50, 0, 0] = STATUS["corrected"]
    assert tr.guide.fit_history(tr.run, 0, 0, 60, 100.0) is None                # 10 frames: too short to fit
    assert seen == [50, 25]
