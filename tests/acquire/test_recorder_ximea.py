"""Whole trials through the Ximea backend against the strict xiapi double, with its faults."""
import threading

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
    assert not s.complete and "camera cam2 disconnected after pulse 14" in s.reason
    with open_trial(s.path) as r:
        assert centre_values(r, 1)[:15] == list(range(15))


def test_triggerbox_unplugged(make):
    rig, devs = make(unplug_box_after=25)
    s = rig.recorder(stall_timeout_s=0.3).record(TrialMeta("m", "s", "t", "simrig"), 300)
    assert not s.complete and "triggerbox stopped responding" in s.reason and "after pulse 24" in s.reason
    assert [c.received for c in s.cameras] == [25, 25]


def test_cancel(make):
    rig, devs = make()
    cancel = threading.Event()
    s = rig.recorder().record(TrialMeta("m", "s", "t", "simrig"), 400, cancel=cancel,
                              progress=lambda p: p.done >= 10 and cancel.set())
    assert not s.complete and s.reason == "cancelled by the user"
    assert all(not d.acquiring for d in devs)          # acquisition stopped on every camera


def test_glitch_trigger_does_not_shift_frames(make, monkeypatch):
    rig, devs = make()
    rig.box.glitch = {7: [1], N - 1: [0]}        # cam2 sees a double edge at pulse 7, cam1 after the last pulse
    s = rig.recorder().record(TrialMeta("m", "s", "t", "simrig"), N)
    assert [c.received for c in s.cameras] == [N, N]
    assert "stray_frame" in [e["kind"] for e in s.cameras[1].events]
    assert any("delivered a frame after the trial's last pulse" in w for w in s.warnings)
    with open_trial(s.path) as r:
        v = centre_values(r, 1)
        # device edges count the glitch (edge 8): it is dropped, and pulse k >= 8 (edge k + 1) stays at row k
        assert v[:8] == list(range(8)) and v[8:] == [k + 1 for k in range(8, N)]
