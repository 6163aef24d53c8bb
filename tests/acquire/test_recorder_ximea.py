"""Whole trials through the Ximea backend against the strict xiapi double, with its faults."""
import re
import threading
import time

import numpy as np
import pytest

from labrig.acquire.rig import open_rig
from labrig.config import ROI, CameraConfig, default_config
from labrig.store.trial import TrialMeta, open_trial

from . import fake_xiapi
from .fake_box import FakeBox
from .fake_xiapi import FakeDevice, make_xiapi

N = 50


@pytest.fixture
def make(tmp_path, monkeypatch):
    opened = []

    def make(*, unplug_box_after=None, **device_faults):
        devices = [FakeDevice(f"3170015{i}", sensor=(256, 64)) for i in range(2)]
        for i, faults in device_faults.items():
            for k, v in faults.items():
                setattr(devices[int(i[-1])], k, v)
        fake_xiapi.install(monkeypatch, make_xiapi(devices))
        cams = [CameraConfig(name=f"cam{i + 1}", backend="ximea", serial=d.serial, roi=ROI(width=64, height=48))
                for i, d in enumerate(devices)]
        cfg = default_config().model_copy(update={"data_dir": tmp_path / "data", "cameras": cams})
        box = FakeBox([d.pulse for d in devices], unplug_after=unplug_box_after)
        rig = open_rig(cfg, box=box)
        opened.append(rig)
        return rig, devices
    yield make
    for r in opened:
        try:
            r.close()
        except Exception:
            pass


def centre_values(r, cam):
    miss = r.missing(cam)
    return [None if miss[k] else int(r.rgb(cam, k)[24, 32, 1]) for k in range(r.n_frames)]


def test_complete_trial_and_counters(make):
    rig, devs = make()
    s = rig.recorder().record(TrialMeta("m", "s", "t", "simrig"), N)
    assert s.complete, s.reason
    assert [c.received for c in s.cameras] == [N, N]
    assert s.cameras[0].counters == {"transport_skipped": 0, "api_skipped": 0, "transport_transferred": N,
                                     "missed_triggers": 0}
    with open_trial(s.path) as r:
        assert centre_values(r, 1) == [k % 251 for k in range(N)]
        assert list(r.counters(0)) == list(range(1, N + 1))
        ts = r.camera_timestamps(0)
        assert np.allclose(np.diff(ts), 1 / 250.0, atol=2e-6)    # the camera stamps the edge time
    for d in devs:
        assert d.calls.index(("set", "trigger_source", "XI_TRG_EDGE_RISING")) < d.calls.index(("start_acquisition",))


def test_dropped_frames(make):
    rig, devs = make(d1={"drop": frozenset({3, 4, 9})})
    s = rig.recorder().record(TrialMeta("m", "s", "t", "simrig"), N)
    assert s.complete and s.cameras[1].missing_pulses == [3, 4, 9]
    assert s.cameras[1].counters["transport_skipped"] == 3
    with open_trial(s.path) as r:
        v = centre_values(r, 1)
        assert v[3] is None and v[4] is None and v[5] == 5 and v[10] == 10


def test_camera_stops_delivering(make):
    rig, devs = make(d0={"drop": frozenset(range(20, 10 ** 6))})
    s = rig.recorder(stall_timeout_s=0.3).record(TrialMeta("m", "s", "t", "simrig"), 300)
    assert not s.complete and "camera cam1 stopped delivering" in s.reason
    with open_trial(s.path) as r:
        assert centre_values(r, 0)[:20] == list(range(20)) and r.missing(0)[20:].all()


def test_camera_unplugged(make):
    rig, devs = make(d1={"unplug_at": 15})
    s = rig.recorder().record(TrialMeta("m", "s", "t", "simrig"), 300)
    # unplugged at edge 15: frame 14 is lost too when it was still queued in the driver (a loaded machine)
    m = re.search(r"camera cam2 disconnected after pulse (\d+)", s.reason)
    assert not s.complete and m and int(m.group(1)) in (13, 14), s.reason
    last = int(m.group(1))
    with open_trial(s.path) as r:
        assert centre_values(r, 1)[:last + 1] == list(range(last + 1))     # every frame it delivered is kept


def test_triggerbox_unplugged(make):
    rig, devs = make(unplug_box_after=25)
    s = rig.recorder(stall_timeout_s=0.3).record(TrialMeta("m", "s", "t", "simrig"), 300)
    assert not s.complete and "triggerbox stopped responding" in s.reason and "after pulse 24" in s.reason
    assert [c.received for c in s.cameras] == [25, 25]


def test_cancel(make):
    rig, devs = make()
    cancel = threading.Event()
    s = rig.recorder().record(TrialMeta("m", "s", "t", "simrig"), 400, cancel=cancel,
                              progress=lambda p: p.phase == "capture" and p.done >= 10 and cancel.set())
    assert not s.complete and s.reason == "cancelled by the user"
    assert all(not d.acquiring for d in devs)          # acquisition stopped on every camera
    # the box is halted at the cancel and the frames of every pulse it sent are kept (drained, not dropped)
    assert s.pulses_emitted < 400
    assert [c.received for c in s.cameras] == [s.pulses_emitted] * len(s.cameras), (s.pulses_emitted, s.cameras)


def test_a_cancel_keeps_the_frames_still_queued_in_the_driver(make, monkeypatch):
    """Cameras that fetch slower than 250 Hz fall behind the pulses: at a cancel, the frames of the pulses
    already sent are captured and queued in the driver; they are drained into the trial, not dropped."""
    rig, devs = make()
    for cam in rig.cameras:
        def slow(*a, _get=cam.get_frame, **k):
            out = _get(*a, **k)
            time.sleep(0.008)                         # 125 frames/s against 250 pulses/s
            return out
        monkeypatch.setattr(cam, "get_frame", slow)
    cancel = threading.Event()
    s = rig.recorder().record(TrialMeta("m", "s", "t", "simrig"), 400, cancel=cancel,
                              progress=lambda p: p.phase == "capture" and p.done >= 20 and cancel.set())
    assert not s.complete and s.reason == "cancelled by the user"
    assert 25 <= s.pulses_emitted < 400                # behind: more pulses out than frames fetched at the cancel
    assert [c.received for c in s.cameras] == [s.pulses_emitted] * 2, (s.pulses_emitted, s.cameras)


def test_glitch_trigger_is_reported_and_located_never_hidden(make, monkeypatch):
    """A stray edge advances the camera's counter: counter first keeps the frames where the counter puts
    them (a timestamp guess could be wrong too), and the box's count and the timestamps expose it, at its pulse."""
    rig, devs = make()
    rig.box.glitch = {7: [1], N - 1: [0]}        # cam2 sees a double edge at pulse 7, cam1 after the last pulse
    s = rig.recorder().record(TrialMeta("m", "s", "t", "simrig"), N)
    assert [c.received for c in s.cameras] == [N, N]
    assert f"counted {N + 1} triggers but the triggerbox emitted {N}" in s.cameras[1].error
    assert "stray edge" in s.cameras[1].error and "from pulse 8" in s.cameras[1].error
    check = [e for e in s.cameras[1].events if e["kind"] == "timestamp_cross_check"][0]
    assert check["disagree_rows"] == list(range(8, N))
    assert "stray edge" in s.cameras[0].error and "extra_frame" in [e["kind"] for e in s.cameras[0].events]
    assert any("delivered a frame after the trial's last pulse" in w for w in s.warnings)
    with open_trial(s.path) as r:
        assert centre_values(r, 1) == list(range(N))      # row k holds the camera's k-th frame (edge k)


def test_late_and_early_trigger_stamps_keep_every_frame_in_its_row(make):
    """The reported failure: trigger stamps 1.5-2.6 ms late at 250 Hz (counter exact) gave wrong rows."""
    late = {k: 1.5e-3 + 1.1e-3 * ((k * 37) % 11) / 10 for k in range(N)}
    early = {k: -3.0e-3 for k in range(0, N, 7)}
    rig, devs = make(d0={"ts_shift": late}, d1={"ts_shift": early, "ts_jitter_s": 3.9e-3, "drop": frozenset({13})})
    s = rig.recorder().record(TrialMeta("m", "s", "t", "simrig"), N)
    assert s.complete, s.reason
    assert s.cameras[0].missing_pulses == [] and s.cameras[1].missing_pulses == [13]
    assert all(c.error == "" for c in s.cameras)
    with open_trial(s.path) as r:
        assert centre_values(r, 0) == [k % 251 for k in range(N)]
        assert centre_values(r, 1) == [None if k == 13 else k % 251 for k in range(N)]
