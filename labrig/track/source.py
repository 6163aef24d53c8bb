"""Where the tracker gets pixels from: trial files, a simulated rig, or any (cam, frame) -> RGB callable.

The tracker only ever asks for small crops, so a source is an object with
``n_frames``, ``camera_names``, ``camera_sides``, ``size`` (W, H),
``calibration`` (RigCalibration or None) and ``crop(cam, frame, x0, y0, x1, y1)``
returning an RGB uint8 crop or None when that camera lost that frame.
``as_source`` adapts a trial path / TrialReader / SimRig / existing source.

A source may also say how long each camera exposed a frame, ``exposure_us``
(per camera, None where not recorded) with the frame rate ``rate_hz``:
:func:`exposure_frames` turns them into the share of a frame period each
camera's exposure lasted (a moving paw's blur, labrig.track.mixing). A trial
file has it from its rig config snapshot (labrig.acquire's recorder stores
every camera's ``exposure_us`` there; so does ``labrig sim``); a simulated rig
from the blur it renders; imported image folders and videos do not record it,
and a source without it has no blur gate.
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
                 size: tuple[int, int] | None = None, missing: ArrayLike | None = None,
                 exposure_us: Sequence[float | None] | None = None, rate_hz: float | None = None) -> None:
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
        self.exposure_us = None if exposure_us is None else list(exposure_us)
        self.rate_hz = rate_hz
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
        self.rate_hz = getattr(reader, "rate_hz", None)
        try:
            config = getattr(reader, "rig_config", None)
        except LabrigError:                  # a damaged config snapshot: no exposure, the frames are still there
            config = None
        self.exposure_us = recorded_exposures(config, self.camera_names)

    def is_missing(self, cam: int, frame: int) -> bool:
        return bool(self._missing[cam, frame])

    def crop(self, cam: int, frame: int, x0: int, y0: int, x1: int, y1: int) -> np.ndarray | None:
        if self._missing[cam, frame]:
            return None
        return np.asarray(self._r.crop(cam, frame, y0, y1, x0, x1))


def recorded_exposures(rig_config: object, names: Sequence[str]) -> list[float | None]:
    """Each camera's exposure (us) in a trial's rig config snapshot (``cameras``: [{name, exposure_us}, ...],
    as labrig.acquire's recorder and ``labrig sim`` store it); None for a camera it does not name."""
    cams = rig_config.get("cameras") if isinstance(rig_config, dict) else None
    got: dict[str, float] = {}
    for c in cams if isinstance(cams, list) else ():
        if isinstance(c, dict) and isinstance(c.get("exposure_us"), (int, float)) and \
                not isinstance(c["exposure_us"], bool) and c["exposure_us"] > 0:
            got[str(c.get("name"))] = float(c["exposure_us"])
    return [got.get(n) for n in names]


def exposure_frames(src: object) -> list[float | None]:
    """Per camera, the share of a frame period its exposure lasted (exposure_us x rate_hz); None where the
    source does not say (no ``exposure_us`` or ``rate_hz``, or none recorded for that camera)."""
    n = len(getattr(src, "camera_names", ()))
    exp, rate = getattr(src, "exposure_us", None), getattr(src, "rate_hz", None)
    if exp is None or not rate or len(exp) != n:
        return [None] * n
    return [None if e is None else float(e) * 1e-6 * float(rate) for e in exp]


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
        names = list(obj.camera_names)
        exposure = getattr(obj, "exposure_us", None)
        return CallableSource(render, obj.n_frames if hasattr(obj, "n_frames") else len(obj.truth.xyz),
                              obj.calibration, camera_names=names, camera_sides=list(obj.sides),
                              exposure_us=None if exposure is None else [float(exposure)] * len(names),
                              rate_hz=getattr(obj, "rate_hz", None))
    if hasattr(obj, "crop") and hasattr(obj, "cameras"):
        return TrialSource(obj)
    raise TrackingError(f"cannot track {type(obj).__name__}: give a trial path, a TrialReader, a SimRig "
                        "or a frame source")
