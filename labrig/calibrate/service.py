"""Calibration use cases shared by the terminal UI and the CLI.

The steps of calibrating at the rig, by name: read an image or the object,
prepare and detect the balls, snap markers from a few named ones, fit every
camera, save the calibration directory, and attach a saved calibration to a
trial (:func:`attach_to_trial`, which says how to get one when there is none).
"""
from __future__ import annotations

import logging
from pathlib import Path

from labrig.geometry.fit import fit_pinhole_dlt
from labrig.calibrate.gates import rig_gates
from labrig.calibrate.io import read_image, read_object_csv
from labrig.calibrate.markers import detect_balls
from labrig.calibrate.report import load_caldir, save_caldir
from labrig.calibrate.rig import calibrate_images, find_markers, prepare_image
from labrig.calibrate.sources import CalibrationImages, calibration_images
from labrig.errors import ConfigError
from labrig.geometry.dlt import project
from labrig.store.trial import attach_calibration

logger = logging.getLogger(__name__)

__all__ = ["CalibrationImages", "attach_to_trial", "calibrate_images", "calibration_images", "detect_balls",
           "find_markers", "load_caldir", "predict_markers", "prepare_image", "read_image", "read_object_csv",
           "rig_gates", "save_caldir"]


def predict_markers(obj, seeds, image_size: tuple[int, int]):
    """(M, 2) predicted pixel position of every object marker from >= 6 named ones (a pinhole fit)."""
    return project(fit_pinhole_dlt(obj, seeds, image_size), obj)


def attach_to_trial(path: str | Path, source: str | Path | None) -> Path:
    """Attach the calibration directory ``source`` to the trial at ``path``; the directory attached.

    ``source`` None: a ConfigError naming what provides one (the Calibrate
    screen's accept, or ``calibration`` in rig.toml).
    """
    if source is None:
        raise ConfigError("no calibration to attach: fit and accept one on the Calibrate screen (3, then a), "
                          "or set calibration = \"DIR\" in rig.toml")
    attach_calibration(path, load_caldir(source))
    logger.info("%s: attached calibration %s", path, source)
    return Path(source)
