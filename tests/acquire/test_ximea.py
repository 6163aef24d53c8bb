"""The Ximea backend against a strict double of xiapipy.xiapi (real names, real Xi_error codes)."""
import numpy as np
import pytest

from labrig.acquire.backends import ximea as xb
from labrig.acquire.backends.ximea import XimeaCamera
from labrig.acquire.camera import ROI, CameraSettings
from labrig.errors import (ConfigError, DeviceDisconnectedError, DeviceError, DeviceNotFoundError,
                           DeviceTimeoutError, VendorSDKMissingError)

from . import fake_xiapi
from .fake_xiapi import FakeDevice, make_xiapi


@pytest.fixture
def bus(monkeypatch):
    devices = [FakeDevice("31700151", sensor=(256, 64)), FakeDevice("31700152", sensor=(256, 64))]
    fake_xiapi.install(monkeypatch, make_xiapi(devices))
    return devices


def opened(serial="31700151", **kw):
    cam = XimeaCamera("cam1", serial=serial, **kw).open()
    cam.configure(CameraSettings(ROI(0, 0, 64, 48), exposure_us=800, gain_db=2.0))
    cam.set_trigger("hardware")
    return cam


def test_missing_package_names_what_to_install(monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "xiapipy", None)
    monkeypatch.setitem(__import__("sys").modules, "ximea", None)
    with pytest.raises(VendorSDKMissingError, match=r"labrig\[ximea\].*libm3api\.so\.2"):
        XimeaCamera("cam1", serial="1").open()


def test_missing_driver_library(monkeypatch):
    def boom(name):
        raise OSError("libm3api.so.2: cannot open shared object file: No such file or directory")
    monkeypatch.setattr(xb.importlib, "import_module", boom)
    with pytest.raises(VendorSDKMissingError, match="libm3api.so.2: cannot open") as err:
        xb.load_xiapi()
    msg = str(err.value)     # the package is there: say the driver is missing, not "pip install xiapipy"
    assert "package is installed but XIMEA's driver library libm3api.so.2" in msg and "pip install" not in msg


def test_absent_serial_lists_connected_cameras(bus):
    with pytest.raises(DeviceNotFoundError, match="connected Ximea cameras: 31700151, 31700152"):
        XimeaCamera("cam1", serial="99999999").open()


def test_capture_sized_and_frames_go_straight_into_the_callers_row(bus):
    """Queue/buffer/commit set before acquisition; each image lands in the preallocated row (no copy)."""
    cam = opened()
    cam.arm()
    p, calls = bus[0].params, bus[0].calls
    start = calls.index(("start_acquisition",))
    assert p["buffers_queue_size"] == xb.QUEUE_FRAMES and p["acq_transport_buffer_commit"] == xb.TRANSPORT_COMMIT
    assert p["buffer_policy"] == "XI_BP_SAFE"
    for name in ("acq_buffer_size", "buffers_queue_size", "acq_transport_buffer_commit"):
        assert max(i for i, c in enumerate(calls) if c[:2] == ("set", name)) < start
    assert calls.index(("set", "acq_buffer_size", p["acq_buffer_size"])) < calls.index(
        ("set", "buffers_queue_size", p["buffers_queue_size"]))      # the queue's maximum depends on it
    rows = np.zeros((3, 48, 64), np.uint8)
    for k in range(3):
        bus[0].pulse(1.0 + k / 250)
    img = cam._img
    copies = []
    real = type(img).get_image_data_numpy
    type(img).get_image_data_numpy = lambda self, *a: copies.append(1) or real(self, *a)
    try:
        for k in range(3):
            row = rows[k]
            out, meta = cam.get_frame(out=row, timeout_s=0.5)
            assert out is row and img.bp == row.ctypes.data
    finally:
        type(img).get_image_data_numpy = real
    assert copies == [] and [int(rows[k, 5, 5]) for k in range(3)] == [0, 1, 2]
    cam.stop()


def test_configuration_uses_real_api_and_order(bus):
    cam = opened()
    cam.arm()
    d = bus[0]
    p = d.params
    assert p["imgdataformat"] == "XI_RAW8" and p["recent_frame"] is False and p["buffer_policy"] == "XI_BP_SAFE"
    assert (p["width"], p["height"], p["exposure"], p["gain"]) == (64, 48, 800, 2.0)
    assert (p["gpi_selector"], p["gpi_mode"], p["trigger_source"]) == ("XI_GPI_PORT1", "XI_GPI_TRIGGER",
                                                                        "XI_TRG_EDGE_RISING")
    calls = d.calls
    start = calls.index(("start_acquisition",))
    assert calls.index(("set", "trigger_source", "XI_TRG_EDGE_RISING")) < start
    assert calls.index(("set", "recent_frame", False)) < start
    assert not any(c[:2] == ("set", "recent_frame") and c[2] for c in calls)   # never enabled
    assert cam.capabilities.size_increment == (16, 2) and cam.capabilities.sensor_size == (256, 64)


def test_open_by_index_reads_serial(bus):
    cam = XimeaCamera("cam2", index=1).open()
    assert cam.serial == "31700152"


def test_frames_counters_timestamps(bus):
    cam = opened()
    cam.arm()
    for k in range(3):
        bus[0].pulse(50.0 + k * 0.004)
    out = np.zeros((48, 64), np.uint8)
    metas = [cam.get_frame(out=out, timeout_s=0.1)[1] for _ in range(3)]
    assert [m.counter for m in metas] == [1, 2, 3]
    assert metas[2].cam_timestamp == pytest.approx(50.008, abs=1e-6)
    assert out[0, 0] == 2 and np.frombuffer(out[0, :4].tobytes(), np.uint32)[0] == 2


def test_timeout_when_no_trigger(bus):
    cam = opened()
    cam.arm()
    with pytest.raises(DeviceTimeoutError, match="no trigger"):
        cam.get_frame(timeout_s=0.02)


def test_dropped_frame_gap_and_counters_after_trial(bus):
    bus[0].drop = frozenset({1})
    cam = opened()
    cam.arm()
    for k in range(3):
        bus[0].pulse(k * 0.004)
    assert [cam.get_frame(timeout_s=0.1)[1].counter for _ in range(2)] == [1, 3]
    cam.stop()
    c = cam.read_counters()
    assert c["transport_skipped"] == 1 and c["transport_transferred"] == 2 and c["api_skipped"] == 0
    assert ("set", "counter_selector", "XI_CNT_SEL_API_SKIPPED_FRAMES") in bus[0].calls


def test_unplugged_camera(bus):
    bus[0].unplug_at = 1
    cam = opened()
    cam.arm()
    bus[0].pulse(0.0)
    cam.get_frame(timeout_s=0.1)
    bus[0].pulse(0.004)
    with pytest.raises(DeviceDisconnectedError, match="disconnected"):
        cam.get_frame(timeout_s=0.1)


def test_open_errors(bus):
    with pytest.raises(DeviceNotFoundError, match="ERROR 56"):
        XimeaCamera("x", serial="999").open()
    bus[1].locked = True
    with pytest.raises(DeviceError, match="locked"):
        XimeaCamera("x", serial="31700152").open()
    bus[1].locked = False
    bus[1].cfa = "XI_CFA_BAYER_GRBG"
    bus[1].params["cfa"] = "XI_CFA_BAYER_GRBG"
    with pytest.raises(ConfigError, match="colour filter XI_CFA_BAYER_GRBG"):
        XimeaCamera("x", serial="31700152", bayer="RGGB").open()


def test_roi_must_fit_camera_increments(bus):
    cam = XimeaCamera("cam1", serial="31700151").open()
    with pytest.raises(ConfigError, match="multiple of 16x2"):
        cam.configure(CameraSettings(ROI(0, 0, 40, 48)))


def test_double_is_strict():
    """A misspelt call, a made-up enum or a setting changed while acquiring fails as on the real module."""
    dev = FakeDevice("1")
    xi = make_xiapi([dev])
    cam = xi.Camera()
    cam.open_device_by_SN("1")
    assert not hasattr(cam, "set_trigger_mode") and not hasattr(cam, "set_recent_frame")
    assert not hasattr(cam, "set_counter_value") and hasattr(cam, "get_counter_value")
    with pytest.raises(KeyError):
        cam.set_trigger_source("XI_TRG_RISING")
    cam.start_acquisition()
    with pytest.raises(xi.Xi_error) as err:
        cam.set_trigger_source("XI_TRG_EDGE_RISING")
    assert err.value.status == 121
    with pytest.raises(xi.Xi_error) as err:
        cam.start_acquisition()
    assert err.value.status == 41
    with pytest.raises(xi.Xi_error) as err:
        cam.get_image(xi.Image(), timeout=5)
    assert err.value.status == 10 and str(err.value) == "ERROR 10: Timeout"


def test_failed_setup_releases_the_camera(bus):
    bus[0].params["cfa"] = "XI_CFA_BAYER_BGGR"
    with pytest.raises(ConfigError):
        XimeaCamera("x", serial="31700151").open()
    assert not bus[0].opened                       # closed again, not left locked
    bus[0].params["cfa"] = "XI_CFA_BAYER_RGGB"
    assert XimeaCamera("x", serial="31700151").open().state == "open"
