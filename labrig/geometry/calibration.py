"""The rig calibration: what a DLT calibration of a camera setup is, as data.

A :class:`RigCalibration` is what the recorder attaches to every trial and
what the tracker reconstructs with. Coefficients are always held in labrig's
convention (0-based pixels, upper-left origin); other conventions are
converted at the CSV boundary (labrig.calibrate.io).
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import json

import numpy as np

from labrig.errors import CalibrationError


@dataclasses.dataclass
class RigCalibration:
    coefs: np.ndarray                      # (C, 11) DLT, upper-left origin, 0-based
    camera_names: list[str]
    image_size: tuple[int, int]            # (width, height) in pixels
    created: str = dataclasses.field(
        default_factory=lambda: _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"))
    object_points: np.ndarray | None = None   # (M, 3) mm, marker-id order
    rms: np.ndarray | None = None             # (C,) px RMS reprojection residual per camera
    marker_residuals: np.ndarray | None = None  # (C, M) px, NaN where not visible
    source: str = ""                          # free text: how it was made
    origin: str = "upper-left"                # always upper-left inside labrig

    def __post_init__(self) -> None:
        self.coefs = np.asarray(self.coefs, dtype=float)
        if self.coefs.ndim != 2 or self.coefs.shape[1] != 11:
            raise CalibrationError(f"calibration coefficients must be (C, 11), got {self.coefs.shape}")
        if len(self.camera_names) != self.coefs.shape[0]:
            raise CalibrationError(
                f"{len(self.camera_names)} camera names for {self.coefs.shape[0]} coefficient sets")
        if not np.all(np.isfinite(self.coefs)):
            raise CalibrationError("calibration coefficients contain NaN or inf")
        if self.origin != "upper-left":
            raise CalibrationError("RigCalibration holds upper-left coefficients; convert at import")
        self.image_size = (int(self.image_size[0]), int(self.image_size[1]))

    @property
    def n_cameras(self) -> int:
        return self.coefs.shape[0]

    def index(self, camera: str | int) -> int:
        """Index of a camera given its name, or its 1-based number as int/str."""
        if isinstance(camera, str) and camera in self.camera_names:
            return self.camera_names.index(camera)
        try:
            i = int(camera) - 1
        except (TypeError, ValueError):
            raise CalibrationError(f"calibration has no camera {camera!r}") from None
        if not 0 <= i < self.n_cameras:
            raise CalibrationError(f"calibration has no camera {camera!r}")
        return i

    def subset(self, cameras: list[str]) -> "RigCalibration":
        idx = [self.index(c) for c in cameras]
        return dataclasses.replace(
            self, coefs=self.coefs[idx], camera_names=[self.camera_names[i] for i in idx],
            rms=None if self.rms is None else self.rms[idx],
            marker_residuals=None if self.marker_residuals is None else self.marker_residuals[idx])

    # --- plain-dict form, used by the HDF5 trial layout and calibration.json ---
    def to_dict(self) -> dict:
        d = {"coefs": self.coefs.tolist(), "camera_names": list(self.camera_names),
             "image_size": list(self.image_size), "created": self.created,
             "source": self.source, "origin": self.origin, "pixel_base": 0}
        for k in ("object_points", "rms", "marker_residuals"):
            v = getattr(self, k)
            d[k] = None if v is None else np.asarray(v, dtype=float).tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RigCalibration":
        try:
            kw = {k: d[k] for k in ("coefs", "camera_names", "image_size")}
        except KeyError as exc:
            raise CalibrationError(f"calibration record lacks field {exc.args[0]!r}") from exc
        for k in ("created", "source"):
            if d.get(k) is not None:
                kw[k] = d[k]
        for k in ("object_points", "rms", "marker_residuals"):
            if d.get(k) is not None:
                kw[k] = np.asarray(d[k], dtype=float)
        if d.get("origin", "upper-left") != "upper-left":
            raise CalibrationError("stored calibration is not in labrig's upper-left convention")
        return cls(**kw)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, allow_nan=True)

    @classmethod
    def from_json(cls, text: str) -> "RigCalibration":
        try:
            return cls.from_dict(json.loads(text))
        except json.JSONDecodeError as exc:
            raise CalibrationError(f"calibration JSON is malformed: {exc}") from exc
