"""Where a calibration's images and object come from: a folder, the simulated rig, or the rig's cameras.

One use case for the Calibrate screen (and any other client): :func:`calibration_images`
returns each camera's prepared RGB image, the balls detected in it and the object's
points (mm). A folder holds ``<camera>.png`` files (``labrig sim -o DIR`` writes them)
and, without ``calibration_object`` in rig.toml, a ``lego_object.csv``. The simulated
rig renders its own Lego object; a real rig grabs one frame per camera of the object
in place, with the object file rig.toml names.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from labrig.calibrate.io import read_image, read_object_csv
from labrig.calibrate.markers import detect_balls
from labrig.calibrate.rig import prepare_image
from labrig.errors import ConfigError

logger = logging.getLogger(__name__)


@dataclass
class CalibrationImages:
    images: dict[str, np.ndarray]    # camera name: prepared RGB image
    dets: dict[str, np.ndarray]      # camera name: (K, 2) detected ball centres, px
    obj: np.ndarray                  # (M, 3) object points, mm


def calibration_images(config, rig, folder: str | Path | None = None) -> CalibrationImages:
    """The images to calibrate from: ``folder`` when given, else the open ``rig`` (simulated or real)."""
    names = list(config.camera_names)
    if folder:
        folder = Path(folder)
        raws = {n: read_image(folder / f"{n}.png") for n in names}
        obj_path = config.calibration_object
        if obj_path is None and not (folder / "lego_object.csv").exists():
            raise ConfigError(f"no calibration object: set calibration_object in rig.toml "
                              f"or put lego_object.csv in {folder}")
        obj = read_object_csv(obj_path or folder / "lego_object.csv")
    elif getattr(rig, "sim", None) is not None:
        sim = rig.sim                      # the simulated Lego object, as the simulator renders it
        raws = {n: sim.render_calibration(i) for i, n in enumerate(names)}
        obj = sim.lego_points
    elif rig is not None:
        if config.calibration_object is None:
            raise ConfigError("set calibration_object (the Lego object CSV) in rig.toml")
        raws = dict(zip(names, rig.grab()))
        obj = read_object_csv(config.calibration_object)
    else:
        raise ConfigError("the rig is not connected: connect it on the Rig screen (1, c) or give "
                          "a folder of calibration images")
    bayers = {c.name: c.bayer for c in config.cameras}
    images = {n: prepare_image(raw, bayers[n] if raw.ndim == 2 else None, None, name=n) for n, raw in raws.items()}
    dets = {n: detect_balls(img).centers for n, img in images.items()}
    logger.info("calibration images of %s from %s", ", ".join(names), folder or "the rig")
    return CalibrationImages(images, dets, np.asarray(obj, float))
