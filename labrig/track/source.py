"""Where the tracker gets pixels from: trial files, a simulated rig, or any (cam, frame) -> RGB callable.

The tracker only ever asks for small crops, so a source is an object with
``n_frames``, ``camera_names``, ``camera_sides``, ``size`` (W, H),
``calibration`` (RigCalibration or None) and ``crop(cam, frame, x0, y0, x1, y1)``
returning an RGB uint8 crop or None when that camera lost that frame.
``as_source`` adapts a trial path / TrialReader / SimRig / existing source.
"""
from __future__ import annotations

import os

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from labrig.conventions import default_camera_sides
from labrig.errors import LabrigError, TrackingError
from labrig.protocols import TrackingSource
from labrig.store.trial import open_trial


class CallableSource:
    """Frames from a callable ``frame_fn(cam, frame) -> (H, W, 3) uint8`` (full frames, cached per camera)."""

    def __init__(self, frame_fn: Callable[[int, int], np.ndarray | None], n_frames: int, calibration: object,
                 camera_names: Sequence[str] | None = None, camera_sides: Sequence[str] | None = None,
                 size: tuple[int, int] | None = None, missing: ArrayLike | None = None) -> None:
        self._fn = frame_fn
        self.n_frames = int(n_frames)
        self.calibration = calibration
        names = camera_names or (calibration.camera_names if calibration is not None else None)
        if not names:
            raise TrackingError("a frame source needs camera names (or a calibration that has them)")
        self.camera_names = list(names)
        self.camera_sides = list(camera_sides or default_camera_sides(len(self.camera_names)))
        if size is None:
            if calibration is None:
                raise TrackingError("a frame source needs the image size (or a calibration that has it)")
            size = calibration.image_size
        self.size = (int(size[0]), int(size[1]))
        self._missing = None if missing is None else np.asarray(missing, bool)
        self._cache: dict[int, tuple[int, np.ndarray]] = {}

    def is_missing(self, cam: int, frame: int) -> bool:
        return bool(self._missing is not None and self._missing[cam, frame])

    def crop(self, cam: int, frame: int, x0: int, y0: int, x1: int, y1: int) -> np.ndarray | None:
        if self.is_missing(cam, frame):
            return None
        hit = self._cache.get(cam)
        if hit is None or hit[0] != frame:
            img = self._fn(cam, frame)
            if img is None:
                return None
            img = np.asarray(img)
            if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
                raise TrackingError(f"camera {cam + 1} frame {frame}: expected (H, W, 3) uint8, got "
                                    f"{img.dtype} {img.shape}")
            self._cache[cam] = hit = (frame, img)
        return hit[1][y0:y1, x0:x1]


class TrialSource:
    """Crops read from a trial file through labrig.store.trial's reader."""

    def __init__(self, reader: object) -> None:
        self._r = reader
        self.n_frames = int(reader.n_frames)
        self.camera_names = [c.name for c in reader.cameras]
        self.camera_sides = [c.side for c in reader.cameras]
        self.size = (int(reader.cameras[0].width), int(reader.cameras[0].height))
        self.calibration = reader.calibration
        self._missing = np.stack([np.asarray(reader.missing(c), bool) for c in range(len(self.camera_names))])

    def is_missing(self, cam: int, frame: int) -> bool:
        return bool(self._missing[cam, frame])

    def crop(self, cam: int, frame: int, x0: int, y0: int, x1: int, y1: int) -> np.ndarray | None:
        if self._missing[cam, frame]:
            return None
        return np.asarray(self._r.crop(cam, frame, y0, y1, x0, x1))


def as_source(obj) -> TrackingSource:
    """A tracking source (labrig.protocols.TrackingSource) from a trial path, a TrialReader,
    a SimRig or a ready source."""
    if isinstance(obj, (str, os.PathLike)):
        try:
            return TrialSource(open_trial(obj))
        except LabrigError:
            raise
        except Exception as exc:  # h5py/OSError from a foreign file
            raise TrackingError(f"cannot open trial {obj}: {exc}") from exc
    if isinstance(obj, TrackingSource):
        return obj
    render = getattr(obj, "render_recorded", None) or getattr(obj, "render_rgb", None)
    if render is not None and hasattr(obj, "calibration"):
        # a simulated rig: track what its recorder would store (noisy Bayer, debayered), not the
        # clean scene - a tracker measured on noise-free colours is measured on the wrong input;
        # a renderer of ready RGB frames only (render_rgb) is taken as it is
        return CallableSource(render, obj.n_frames if hasattr(obj, "n_frames") else len(obj.truth.xyz),
                              obj.calibration, camera_names=list(obj.camera_names),
                              camera_sides=list(obj.sides))
    if hasattr(obj, "crop") and hasattr(obj, "cameras"):
        return TrialSource(obj)
    raise TrackingError(f"cannot track {type(obj).__name__}: give a trial path, a TrialReader, a SimRig "
                        "or a frame source")
