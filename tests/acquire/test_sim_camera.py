"""The simulated camera obeys a real camera's rules and injects the faults it is asked to."""
import numpy as np
import pytest

from labrig.acquire.backends.sim import SimCamera, SimFaults
from labrig.acquire.camera import ROI, CameraSettings
from labrig.errors import ConfigError, DeviceDisconnectedError, DeviceError, DeviceTimeoutError

from .helpers import H, W, ManualPulses, TinySource, value


def make(faults=None, **kw):
    pulses = ManualPulses()
    cam = SimCamera("cam1", 0, TinySource(), pulses, faults=faults, **kw).open()
    return cam, pulses


def frames(cam, n):
    out = []
    for _ in range(n):
        img, meta = cam.get_frame(timeout_s=0.2)
        out.append((int(img[0, 0]), meta.counter))
    return out


def test_no_frames_before_arm_and_counter_restarts():
    cam, pulses = make()
    pulses.fire(3)                                   # before arming: ignored
    with pytest.raises(DeviceError, match="before arm"):
        cam.get_frame(timeout_s=0.01)
    cam.arm()
    with pytest.raises(DeviceTimeoutError, match="no trigger"):
        cam.get_frame(timeout_s=0.02)                # armed, but no pulse: no frame
    pulses.fire(2)
    got = frames(cam, 2)
    assert [c for _, c in got] == [1, 2]
    assert [v for v, _ in got] == [value(0, 0), value(0, 1)]   # pulse numbers count from arm
    cam.stop()
    cam.arm()
    pulses.fire(1)
    assert frames(cam, 1)[0][1] == 1                 # counter restarts on arm


def test_settings_refused_while_armed_and_validated():
    cam, _ = make()
    with pytest.raises(ConfigError, match="Bayer phase"):
        cam.configure(CameraSettings(ROI(1, 0, 32, 32)))
    with pytest.raises(ConfigError, match="does not fit"):
        cam.configure(CameraSettings(ROI(0, 0, W + 2, H)))
    cam.configure(CameraSettings(ROI(2, 4, 32, 16), exposure_us=500))
    assert cam.frame_shape == (16, 32)
    cam.arm()
    with pytest.raises(DeviceError, match="while armed"):
        cam.configure(CameraSettings(ROI(0, 0, 32, 16)))
    with pytest.raises(DeviceError, match="while armed"):
        cam.set_trigger("software")


def test_drop_and_missed_trigger_faults():
    cam, pulses = make(SimFaults(drop={1}, missed_triggers={3}))
    cam.arm()
    pulses.fire(5)
    got = frames(cam, 3)
    # pulse 1 lost in transport (counter 2 never seen); pulse 3 not seen by the camera (no counter)
    assert got == [(value(0, 0), 1), (value(0, 2), 3), (value(0, 4), 4)]
    cam.stop()
    assert cam.read_counters() == {"transport_skipped": 1, "api_skipped": 0, "missed_triggers": 1,
                                   "transport_transferred": 3}


def test_late_frame_is_delivered_late():
    cam, pulses = make(SimFaults(late={0: 0.15}))
    cam.arm()
    pulses.fire(1)
    with pytest.raises(DeviceTimeoutError):
        cam.get_frame(timeout_s=0.05)
    img, meta = cam.get_frame(timeout_s=0.5)
    assert meta.counter == 1 and img[0, 0] == value(0, 0)


def test_stop_after_and_disconnect():
    cam, pulses = make(SimFaults(stop_after=2))
    cam.arm()
    pulses.fire(4)
    assert len(frames(cam, 2)) == 2
    with pytest.raises(DeviceTimeoutError):
        cam.get_frame(timeout_s=0.05)
    cam2, pulses2 = make(SimFaults(disconnect_at=1))
    cam2.arm()
    pulses2.fire(3)
    with pytest.raises(DeviceDisconnectedError, match="unplugged"):
        cam2.get_frame(timeout_s=0.05)


def test_queue_overflow_counts_api_skips():
    cam, pulses = make(queue_frames=3)
    cam.arm()
    pulses.fire(5)
    assert len(frames(cam, 3)) == 3
    assert cam.read_counters()["api_skipped"] == 2


def test_prerender_replays_bank_without_rendering():
    cam, pulses = make(prerender=4)
    cam.arm()
    calls = cam.source.calls
    assert calls == 4
    pulses.fire(6)
    got = frames(cam, 6)
    assert [v for v, _ in got] == [value(0, k % 4) for k in range(6)]
    assert cam.source.calls == calls


def test_software_trigger_and_free_run():
    cam, _ = make()
    cam.set_trigger("software")
    cam.arm()
    cam.trigger_software()
    assert frames(cam, 1)[0][1] == 1
    cam.stop()
    cam.set_trigger("free_run")
    cam.arm()
    assert len(frames(cam, 3)) == 3                  # comes by itself at free_run_hz
    cam.close()
    assert cam.state == "closed"


def test_out_buffer_checked():
    cam, pulses = make()
    cam.arm()
    pulses.fire(1)
    with pytest.raises(ValueError, match="out buffer"):
        cam.get_frame(out=np.zeros((2, 2), np.uint8))
    out = np.zeros((H, W), np.uint8)
    img, _ = cam.get_frame(out=out, timeout_s=0.1)
    assert img is out and out[0, 0] == value(0, 0)
