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


def test_missed_trigger_is_reported_by_counter_check_not_moved(make_rig):
    """Counter first: a trigger the camera missed (counter did not advance) is not "repaired" from
    timestamps; the box's pulse count exposes it and the timestamps say from which pulse on."""
    rig = make_rig(faults={"cam1": SimFaults(missed_triggers={10})})
    s = rig.recorder().record(meta(), N)
    assert s.cameras[0].missing_pulses == [N - 1]            # N - 1 frames in rows 0..N-2, by counter
    assert f"counted {N - 1} triggers but the triggerbox emitted {N}" in s.cameras[0].error
    assert any("missed" in w and "from pulse 10" in w for w in s.warnings)
    check = [e for e in s.cameras[0].events if e["kind"] == "timestamp_cross_check"][0]
    assert check["disagree_rows"][0] == 10 and check["n_disagree"] == N - 1 - 10
    assert s.cameras[1].error == "" and s.cameras[1].missing_pulses == []
    with open_trial(s.path) as r:
        got = frame_values(r, 0)
        assert got[11] == value(0, 12)          # kept where its counter put it


def test_lying_timestamps_never_move_a_frame_on_the_sim_rig(make_rig):
    """Trigger stamps 1.5-2.6 ms late, early ones, jitter up to a whole period, counter gaps: every frame stays
    in its counter row, and the cross-check reports the disagreements per frame."""
    late = {k: 1.5e-3 + 1.1e-3 * ((k * 37) % 11) / 10 for k in range(N)}
    early = {k: -3.5e-3 for k in range(3, N, 5)}
    rig = make_rig(faults={"cam1": SimFaults(ts_shift=late, drop={7}),
                           "cam2": SimFaults(ts_shift=early, ts_jitter_s=4.0e-3, ts_seed=3, drop={20, 21})})
    s = rig.recorder().record(meta(), N)
    assert s.complete, s.reason
    assert s.cameras[0].missing_pulses == [7] and s.cameras[1].missing_pulses == [20, 21]
    assert all(c.error == "" for c in s.cameras)
    check = [e for e in s.cameras[1].events if e["kind"] == "timestamp_cross_check"][0]
    assert check["n_disagree"] > 0 and len(check["offsets_periods"]) == N      # stored per frame
    assert any("cam2: the timestamps of" in w and "stay in their counter rows" in w for w in s.warnings)
    with open_trial(s.path) as r:
        for c, gone in ((0, {7}), (1, {20, 21})):
            got = frame_values(r, c)
            keep = [k for k in range(N) if k not in gone]
            assert np.array_equal(got[keep], expected(c, keep)) and all(got[k] == 0 for k in gone)


def test_last_frame_lost_is_a_missing_row_not_a_stall(make_rig):
    rig = make_rig(faults={"cam1": SimFaults(drop={N - 1}), "cam2": SimFaults(drop={N - 1})})
    s = rig.recorder(stall_timeout_s=0.3).record(meta(), N)
    assert s.complete, s.reason
    assert [c.missing_pulses for c in s.cameras] == [[N - 1], [N - 1]]
    assert all(c.error == "" for c in s.cameras) and not any("stopped" in w for w in s.warnings)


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
    n = s.cameras[0].received     # 20, or 19 when frame 19 was still in the unplugged camera's queue (load)
    assert not s.complete and f"camera cam1 disconnected after pulse {n - 1}" in s.reason and n in (19, 20)
    assert "disconnected" in s.cameras[0].error
    with open_trial(s.path) as r:
        assert np.array_equal(frame_values(r, 0)[:n], expected(0, range(n)))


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
    """A TrialWriter whose disk fills after `room` raw frames (capture) or `room` RGB frames (saving)."""
    def __init__(self, inner, room, at="rgb"):
        self.inner, self.room, self.at = inner, room, at
        self.lock, self.n = threading.Lock(), 0      # two saver threads write RGB at once

    def _room(self):
        with self.lock:
            self.n += 1
            if self.n > self.room:
                raise DiskSpaceError(f"disk full while writing {self.inner.partial}")

    def write_raw(self, *a, **kw):
        if self.at == "raw":
            self._room()
        self.inner.write_raw(*a, **kw)

    def write_rgb(self, *a, **kw):
        if self.at == "rgb":
            self._room()
        self.inner.write_rgb(*a, **kw)

    def __getattr__(self, name):
        return getattr(self.inner, name)


@pytest.mark.parametrize("mode", ["stream", "after"])
def test_disk_full_during_saving_keeps_every_frame_resumable(make_rig, mode):
    """ENOSPC while debayering: every captured frame stays (raw), the file is closed as a
    resumable .partial with the reason, and the summary says what is on disk."""
    rig = make_rig()
    rec = rig.recorder(save_mode=mode, writer_factory=lambda *a, **kw: FillingDisk(TrialWriter.create(*a, **kw), 30))
    s = rec.record(meta(), N)
    assert not s.complete and "disk full" in s.reason and "resume" in s.reason
    assert [c.received for c in s.cameras] == [N, N] and s.rgb_pending == 2 * N - 30
    assert s.path.name.endswith(".partial")
    with open_trial(s.path) as r:
        assert not r.complete and "disk full" in r.reason
        assert (~r.missing(0)).all() and (~r.missing(1)).all()
        for c in range(2):     # saved rows from rgb, the rest debayered from the raw frames on read
            assert np.array_equal(frame_values(r, c), expected(c, range(N)))
        assert r.rgb_pending(0) + r.rgb_pending(1) == 2 * N - 30


def test_disk_full_during_capture_ends_the_trial_cleanly(make_rig):
    rig = make_rig()
    rec = rig.recorder(writer_factory=lambda *a, **kw: FillingDisk(TrialWriter.create(*a, **kw), 30, at="raw"))
    s = rec.record(meta(), 400)
    assert not s.complete and "disk full" in s.reason
    assert sum(c.received for c in s.cameras) == 30 and s.rgb_pending == 0
    with open_trial(s.path) as r:
        assert not r.complete and "disk full" in r.reason
        got = [int((~r.missing(c)).sum()) for c in range(2)]
        assert got == [c.received for c in s.cameras]
        for c in range(2):
            rows = np.flatnonzero(~r.missing(c))
            assert np.array_equal(frame_values(r, c)[rows], expected(c, rows))


def test_cancel(make_rig):
    rig = make_rig()
    cancel = threading.Event()

    def progress(p):
        if p.phase == "capture" and p.done >= 20:
            cancel.set()
    s = rig.recorder().record(meta(), 500, progress=progress, cancel=cancel)
    assert not s.complete and s.reason == "cancelled by the user"
    assert 20 <= s.cameras[0].received < 500
    assert s.pulses_emitted < 500                       # the box is stopped at the cancel
    # timed from the trial's real last pulse (the cancel), not from where 500 pulses would have ended
    assert 0.0 <= s.raw_safe_s < 1.0 and 0.0 <= s.rgb_ready_s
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
    with pytest.raises(RecordingError, match="not shorter than the pulse period|cannot take a frame at every"):
        rig.recorder().record(meta(), 10, rate_hz=1200.0)
    with pytest.raises(RecordingError, match=r"exposure 1000 us \+ readout 257 us of 48 lines .* period 1111 us"):
        rig.recorder().record(meta(), 10, rate_hz=900.0)   # exposure alone would pass (1000 < 1111 us)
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
    first = rig.pool.get([(20, c.height, c.width) for c in rig.cameras])[0].ring
    s = rig.recorder().record(meta("b"), 20)
    assert s.complete and rig.pool.get([(20, c.height, c.width) for c in rig.cameras])[0].ring is first


def test_straw_lab_box_records_with_host_stop(make_rig):
    """An unmodified Straw Lab v14 box (no I?/X=, first electrical pulse at count phase 1): S1, S2 at N."""
    from labrig.triggerbox.client import TriggerBox
    box = TriggerBox.open("sim", flavor="strawlab", boot_delay=0.0, clock_interval=None)
    rig = make_rig(box=box)
    assert box.extensions == 0
    s = rig.recorder().record(meta(), N)
    assert s.complete, s.reason
    assert [c.received for c in s.cameras] == [N, N] and all(c.error == "" for c in s.cameras), \
        [c.error for c in s.cameras]
    with open_trial(s.path) as r:
        assert np.array_equal(frame_values(r, 0), expected(0, range(N)))
        tb = r.triggerbox_settings
        assert tb["stop"].startswith("host") and tb["pulses_emitted_total"] == N + tb["extra_pulses"]
    assert box.emulator.count >= N + 1 and not box.emulator.running


def test_straw_lab_box_stopped_exactly_at_bottom(make_rig):
    """S2 landing on the tick where TCNT1 wraps to 0: D9 has just risen, so one more pulse reached the
    cameras than the box counts. The host stop reads TCNT1 = 0 (which simavr also reads in the low gap);
    the trial is complete, every camera keeps pulses 0..N-1, and the uncounted pulse is said, not called
    a stray edge (a CI run met this by chance: camera counted N + 1, box N)."""
    from labrig.triggerbox.client import TriggerBox
    box = TriggerBox.open("sim", flavor="strawlab", boot_delay=0.0, clock_interval=None)
    em = box.emulator
    plain_stop = em._stop

    def stop_at_bottom():            # the trial's S2: run the timer on to its next BOTTOM, then stop there
        if em.running and em.count >= N + box.first_pulse_count:
            wrap, cmp_ = em._next_events(em._seg_done)
            if cmp_ is None or wrap < cmp_:      # half a tick past BOTTOM: the float time lands on its tick
                em.advance(em._seg_t + (wrap + 0.5) / em._f_tick())
        plain_stop()
    em._stop = stop_at_bottom
    rig = make_rig(box=box)
    s = rig.recorder().record(meta(), N)
    assert em.level == 1 and em.tcnt == 0, (em.level, em.tcnt)
    assert s.complete, s.reason
    assert [c.received for c in s.cameras] == [N, N] and all(c.error == "" for c in s.cameras), \
        [c.error for c in s.cameras]
    assert any("does not count, reached the cameras" in w for w in s.warnings), s.warnings
    assert not any("stray" in w for w in s.warnings), s.warnings
    with open_trial(s.path) as r:
        assert np.array_equal(frame_values(r, 0), expected(0, range(N)))
        assert r.triggerbox_settings["uncounted_pulse_possible"] is True


def test_straw_lab_box_extra_pulses_are_recorded_not_stored(make_rig, monkeypatch):
    """A late host S2 (here forced 6 ms late: > one period at 250 Hz) lets extra pulses out: every camera
    keeps exactly pulses 0..N-1, the extra ones are in the summary, and nothing is called a stray edge."""
    from labrig.triggerbox import hoststop
    from labrig.triggerbox.client import TriggerBox
    monkeypatch.setattr(hoststop, "GUARD_S", 6e-3)
    box = TriggerBox.open("sim", flavor="strawlab", boot_delay=0.0, clock_interval=None)
    rig = make_rig(box=box)
    s = rig.recorder().record(meta(), N)
    assert s.complete, s.reason
    assert [c.received for c in s.cameras] == [N, N] and all(c.error == "" for c in s.cameras)
    assert any("extra_frame" == e["kind"] for e in s.cameras[0].events)
    extra = [w for w in s.warnings if "pulse(s) after the trial's" in w]
    assert len(extra) == 1 and f"pulses 0..{N - 1} are kept" in extra[0]
    assert not any("stray" in w or "delivered a frame after" in w for w in s.warnings), s.warnings
    with open_trial(s.path) as r:
        assert np.array_equal(frame_values(r, 1), expected(1, range(N)))
        assert r.triggerbox_settings["extra_pulses"] >= 1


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
