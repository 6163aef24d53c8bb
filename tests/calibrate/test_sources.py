"""Where the Calibrate screen's images come from: a folder, the simulated rig, or a clear error."""
import numpy as np
import pytest

from labrig.calibrate.service import calibration_images
from labrig.config import default_config
from labrig.errors import ConfigError


def test_no_rig_and_no_folder_says_how_to_get_images():
    with pytest.raises(ConfigError, match="not connected.*Rig screen"):
        calibration_images(default_config(), None, "")


def test_a_folder_without_an_object_file_names_what_is_missing(tmp_path):
    import cv2
    cfg = default_config()
    for n in cfg.camera_names:
        cv2.imwrite(str(tmp_path / f"{n}.png"), np.zeros((40, 60, 3), np.uint8))
    with pytest.raises(ConfigError, match="lego_object.csv"):
        calibration_images(cfg, None, tmp_path)


def test_a_real_rig_without_an_object_file_is_refused_before_grabbing():
    class Rig:
        sim = None

        def grab(self):
            raise AssertionError("grabbed without an object file")
    with pytest.raises(ConfigError, match="calibration_object"):
        calibration_images(default_config(), Rig(), None)
