"""Whole trials on the simulated rig (real triggerbox emulator in real time, tiny frames), incl. every fault."""
import threading

import numpy as np
import pytest

from labrig.acquire.backends.sim import SimFaults
from labrig.acquire.preview import Preview
from labrig.acquire.rig import open_rig
from labrig.errors import DiskSpaceError, RecordingError
from labrig.store.trial import TrialMeta, TrialWriter, open_trial

from .helpers import TinySource, frame_values, small_config, value

N = 60


@pytest.fixture
def make_rig(tmp_path):
    rigs = []

    def make(n_cams=2, faults=None, **kw):
        rig = open_rig(small_config(tmp_path, n_cams), sim_source=TinySource(), faults=faults, **kw)
        rigs.append(rig)
        return rig
    yield make
    for r in rigs:
        r.close()


def meta(trial="t1"):
    return TrialMeta("mouse1", "s1", trial, "simrig")


def expected(c, rows):
    return np.array([value(c, k) for k in rows])


@pytest.mark.parametrize("mode", ["stream", "after"])
def test_complete_trial(make_rig, mode):
    rig = make_rig()
    events = []
    preview = Preview(2, ["RGGB", "RGGB"], max_hz=1000.0)
    s = rig.recorder(save_mode=mode, preview=preview).record(meta(), N, progress=events.append)
    assert s.complete and s.reason == "" and s.save_mode == mode
    assert s.pulses_emitted == N and [c.received for c in s.cameras] == [N, N]
    assert all(c.missing_pulses == [] for c in s.cameras)
    assert s.achieved_rate_hz == pytest.approx(250.0, rel=1e-3)
    assert s.duration_s == pytest.approx(N / 250.0, rel=1e-3)
    with open_trial(s.path) as r:
        assert r.complete and r.n_frames == N
        for c in range(2):
            assert np.array_equal(frame_values(r, c), expected(c, range(N)))
            assert list(r.counters(c)) == list(range(1, N + 1))
            assert list(r.pulses(c)) == list(range(N))
        assert r.summary["frames_received"] == 2 * N
        assert r.triggerbox_settings["n_pulses"] == N
        assert r.clock_samples.shape[1] == 4
    assert {e.phase for e in events} == {"capture", "save"} and events[-1].done == N
    assert preview.taken[0] > 0 and preview.latest_rgb(0) is not None


def test_dropped_frames_are_holes_at_their_pulse(make_rig):
    rig = make_rig(faults={"cam2": SimFaults(drop={5, 6})})
    events = []
    s = rig.recorder().record(meta(), N, progress=events.append)
    assert s.complete
    live = [e for e in events if e.phase == "capture"]
    assert live[-1].received == (N, N - 2) and live[-1].missing == (0, 2)    # live per-camera counters
    assert all(e.missing[1] <= 2 and e.missing[0] == 0 for e in live)
    assert s.cameras[0].missing_pulses == [] and s.cameras[1].missing_pulses == [5, 6]
    assert s.cameras[1].counters["transport_skipped"] == 2
    assert any("transport skipped" in w for w in s.warnings)
    with open_trial(s.path) as r:
        got = frame_values(r, 1)
        assert got[5] == 0 and got[6] == 0 and list(r.missing(1).nonzero()[0]) == [5, 6]
        keep = [k for k in range(N) if k not in (5, 6)]
        assert np.array_equal(got[keep], expected(1, keep))       # pulse 7 stays at row 7: no shift


def test_missed_trigger_is_placed_by_timestamps(make_rig):
    rig = make_rig(faults={"cam1": SimFaults(missed_triggers={10})})
    s = rig.recorder().record(meta(), N)
    assert s.cameras[0].missing_pulses == [10]
    assert [e["kind"] for e in s.cameras[0].events] == ["missed_trigger"]
    with open_trial(s.path) as r:
        got = frame_values(r, 0)
        assert got[11] == value(0, 11) and got[N - 1] == value(0, N - 1)


def test_camera_that_stops_delivering_ends_trial(make_rig):
    rig = make_rig(faults={"cam2": SimFaults(stop_after=30)})
    s = rig.recorder(stall_timeout_s=0.3).record(meta(), 200)
    assert not s.complete
    assert "camera cam2 stopped delivering frames" in s.reason and "after pulse 29" in s.reason
    assert s.cameras[1].received == 30
    with open_trial(s.path) as r:
        assert not r.complete and "cam2" in r.reason
        assert np.array_equal(frame_values(r, 1)[:30], expected(1, range(30)))
        assert r.missing(1)[30:].all()
        n0 = s.cameras[0].received
        assert n0 >= 30 and np.array_equal(frame_values(r, 0)[:n0], expected(0, range(n0)))


def test_camera_disconnect_mid_trial(make_rig):
    rig = make_rig(faults={"cam1": SimFaults(disconnect_at=20)})
    s = rig.recorder().record(meta(), 200)
    assert not s.complete and "camera cam1 disconnected after pulse 19" in s.reason
    assert s.cameras[0].received == 20 and "disconnected" in s.cameras[0].error
    with open_trial(s.path) as r:
        assert np.array_equal(frame_values(r, 0)[:20], expected(0, range(20)))


def test_triggerbox_unplugged_mid_trial(make_rig):
    rig = make_rig()
    port = rig.box.port

    def pull(index, t):
        if index == 25:
            port.unplug()
            port.runner.close()           # no power, no pulses
    rig.box.emulator.add_pulse_listener(pull)
    s = rig.recorder(stall_timeout_s=0.3).record(meta(), 200)
    assert not s.complete and "triggerbox stopped responding" in s.reason
    assert s.pulses_emitted is None
    got = s.cameras[0].received
    assert 20 <= got <= 30
    with open_trial(s.path) as r:
        assert not r.complete
        assert np.array_equal(frame_values(r, 0)[:got], expected(0, range(got)))


def test_full_disk_is_refused_before_arming(make_rig, monkeypatch):
    rig = make_rig()
    import shutil
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=1000))
    with pytest.raises(DiskSpaceError, match="not enough free disk space"):
        rig.recorder().record(meta(), N)
    assert all(c.state == "open" for c in rig.cameras)
    assert not list((rig.config.data_dir).rglob("*.h5*"))


class FillingDisk:
    """A TrialWriter whose disk fills after `room` frames."""
    def __init__(self, inner, room):
        self.inner, self.room = inner, room

    def write_frame(self, *a, **kw):
        if self.inner.frames_written.sum() >= self.room:
            raise DiskSpaceError(f"disk full while writing {self.inner.partial}")
        self.inner.write_frame(*a, **kw)

    def __getattr__(self, name):
        return getattr(self.inner, name)


@pytest.mark.parametrize("mode", ["stream", "after"])
def test_disk_full_during_saving(make_rig, mode):
    rig = make_rig()
    rec = rig.recorder(save_mode=mode, writer_factory=lambda *a, **kw: FillingDisk(TrialWriter.create(*a, **kw), 30))
    s = rec.record(meta(), N)
    assert not s.complete and "disk full" in s.reason
    with open_trial(s.path) as r:
        assert not r.complete and "disk full" in r.reason
        saved = ~r.missing(0)
        assert saved[:15].all() and saved.sum() + (~r.missing(1)).sum() == 30
        assert np.array_equal(frame_values(r, 0)[:15], expected(0, range(15)))


def test_cancel(make_rig):
    rig = make_rig()
    cancel = threading.Event()

    def progress(p):
        if p.phase == "capture" and p.done >= 20:
            cancel.set()
    s = rig.recorder().record(meta(), 500, progress=progress, cancel=cancel)
    assert not s.complete and s.reason == "cancelled by the user"
    assert 20 <= s.cameras[0].received < 500
    with open_trial(s.path) as r:
        n = s.cameras[0].received
        assert np.array_equal(frame_values(r, 0)[:n], expected(0, range(n)))
    s2 = rig.recorder().record(meta("t2"), 20)      # the rig is usable again afterwards
    assert s2.complete


def test_ctrl_c(make_rig):
    rig = make_rig()
    fired = []

    def progress(p):
        if p.phase == "capture" and p.done >= 10 and not fired:
            fired.append(1)
            raise KeyboardInterrupt
    s = rig.recorder().record(meta(), 500, progress=progress)
    assert not s.complete and "interrupted (Ctrl-C)" in s.reason
    with open_trial(s.path) as r:
        assert not r.complete and (~r.missing(0)).sum() == s.cameras[0].received >= 10


def test_refusals(make_rig):
    rig = make_rig()
    with pytest.raises(RecordingError, match="positive integer"):
        rig.recorder().record(meta(), 0)
    with pytest.raises(RecordingError, match="not shorter than the pulse period"):
        rig.recorder().record(meta(), 10, rate_hz=1200.0)
    s = rig.recorder().record(meta(), 10)
    with pytest.raises(RecordingError, match="already exists"):
        rig.recorder().record(meta(), 10)
    assert s.complete


def test_late_frames_within_the_stall_timeout_are_kept(make_rig):
    rig = make_rig(faults={"cam1": SimFaults(late={10: 0.15, 11: 0.15})})
    s = rig.recorder(stall_timeout_s=0.5).record(meta(), N)
    assert s.complete and [c.received for c in s.cameras] == [N, N]
    with open_trial(s.path) as r:
        assert np.array_equal(frame_values(r, 0), expected(0, range(N)))


def test_buffers_are_kept_between_trials_of_one_rig(make_rig):
    rig = make_rig()
    rig.recorder().record(meta("a"), 20)
    first = rig.pool.get([(20, c.height, c.width) for c in rig.cameras])[0].raw
    s = rig.recorder().record(meta("b"), 20)
    assert s.complete and rig.pool.get([(20, c.height, c.width) for c in rig.cameras])[0].raw is first


def test_box_without_exactly_n_is_refused_before_any_file(make_rig):
    rig = make_rig()
    rig.box.extensions = 0                    # what the Straw Lab v14 firmware reports
    with pytest.raises(RecordingError, match="cannot emit exactly N pulses"):
        rig.recorder().record(meta(), 10)
    assert not list(rig.config.data_dir.rglob("*.h5*"))


def test_rig_calibration_is_attached_to_every_later_trial(tmp_path):
    from labrig.geometry.calibration import RigCalibration
    from .helpers import H, W
    caldir = tmp_path / "cal"
    coefs = np.tile(np.arange(1.0, 12.0), (2, 1))
    caldir.mkdir()
    save = lambda cal: (caldir / "calibration.json").write_text(cal.to_json())  # noqa: E731
    save(RigCalibration(coefs=coefs, camera_names=["cam1", "cam2"], image_size=(W, H)))
    cfg = small_config(tmp_path, 2, calibration=caldir)
    with open_rig(cfg, sim_source=TinySource()) as rig:
        rec = rig.recorder()
        s1 = rec.record(meta("t1"), 10)
        coefs2 = coefs * 2
        save(RigCalibration(coefs=coefs2, camera_names=["cam1", "cam2"], image_size=(W, H)))
        s2 = rec.record(meta("t2"), 10)
    with open_trial(s1.path) as r1, open_trial(s2.path) as r2:
        assert np.array_equal(r1.calibration.coefs, coefs)
        assert np.array_equal(r2.calibration.coefs, coefs2)     # the calibration in force at each trial


def test_calibration_for_other_cameras_is_refused_before_any_file(tmp_path):
    from labrig.geometry.calibration import RigCalibration
    from .helpers import H, W
    caldir = tmp_path / "cal"
    caldir.mkdir()
    (caldir / "calibration.json").write_text(
        RigCalibration(coefs=np.ones((2, 11)), camera_names=["camA", "camB"], image_size=(W, H)).to_json())
    with open_rig(small_config(tmp_path, 2, calibration=caldir), sim_source=TinySource()) as rig:
        with pytest.raises(RecordingError, match="is for cameras"):
            rig.recorder().record(meta("t1"), 10)
    assert not list((tmp_path / "data").rglob("*.h5*"))
