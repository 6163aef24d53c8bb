"""Real Ximea cameras (run with `pytest --ximea`; needs xiapipy, the XIMEA driver and a camera)."""
import numpy as np
import pytest

from labrig.acquire.backends.ximea import XimeaCamera
from labrig.acquire.camera import ROI, CameraSettings


@pytest.fixture
def camera(request):
    if not request.config.getoption("--ximea"):
        pytest.skip("real Ximea tests need --ximea")
    cam = XimeaCamera("hw0", index=0).open()        # VendorSDKMissingError says what to install
    yield cam
    cam.close()


def test_software_triggered_frames_have_consecutive_counters(camera):
    w, h = camera.capabilities.sensor_size
    iw, ih = camera.capabilities.size_increment
    roi = ROI(0, 0, max(iw, (w // 4) // iw * iw), max(ih, (h // 4) // ih * ih))
    camera.configure(CameraSettings(roi, exposure_us=1000, gain_db=0.0))
    camera.set_trigger("software")
    camera.arm()
    counters = []
    for _ in range(5):
        camera.trigger_software()
        img, meta = camera.get_frame(timeout_s=1.0)
        assert img.shape == (roi.height, roi.width) and img.dtype == np.uint8
        counters.append(meta.counter)
    camera.stop()
    assert np.all(np.diff(counters) == 1)
    assert camera.read_counters()["transport_skipped"] == 0
