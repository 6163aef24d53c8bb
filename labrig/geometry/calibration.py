"""The rig calibration: what a DLT calibration of a camera setup is, as data.

A :class:`RigCalibration` is what the recorder attaches to every trial and
what the tracker reconstructs with: the cameras' DLT coefficients, names,
image size and the side of the animal each camera sees, with the geometry a
rig needs (``project``, ``reconstruct``, ``pairs``, ``cameras_on``; in the
manner of aniposelib's CameraGroup). Coefficients are always held in labrig's
convention (0-based pixels, upper-left origin); other conventions are
converted at the CSV boundary (labrig.calibrate.io).
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import json

import numpy as np

from labrig.conventions import SIDES, default_camera_sides
from labrig.errors import CalibrationError
from labrig.geometry import dlt
from labrig.geometry.lens import LensDLT, undistort_cameras


@dataclasses.dataclass
class RigCalibration:
    coefs: np.ndarray                      # (C, 11) DLT, upper-left origin, 0-based
    camera_names: list[str]
    image_size: tuple[int, int]            # (width, height) in pixels
    created: str = dataclasses.field(
        default_factory=lambda: _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))
    object_points: np.ndarray | None = None   # (M, 3) mm, marker-id order
    rms: np.ndarray | None = None             # (C,) px RMS reprojection residual per camera
    marker_residuals: np.ndarray | None = None  # (C, M) px, NaN where not visible
    source: str = ""                          # free text: how it was made
    origin: str = "upper-left"                # always upper-left inside labrig
    sides: list[str] | None = None            # side each camera sees; None: labrig's default order
    distortion: np.ndarray | None = None      # (C, 7) [cx, cy, f, k1, k2, p1, p2] (geometry.distortion); None = plain DLT
    gates: list | None = None                 # per camera: calibrate.gates.Gate.to_dict()
    override: str = ""                        # why it was accepted although a gate failed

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
        self.sides = default_camera_sides(self.n_cameras) if self.sides is None else list(self.sides)
        if len(self.sides) != self.n_cameras or any(s not in SIDES for s in self.sides):
            raise CalibrationError(f"camera sides {self.sides} must be one of {SIDES} per camera "
                                   f"({self.n_cameras} cameras)")
        if self.distortion is not None:
            self.distortion = np.asarray(self.distortion, dtype=float)
            if self.distortion.shape != (self.coefs.shape[0], 7) or not np.all(np.isfinite(self.distortion)):
                raise CalibrationError(f"lens distortion must be finite (C, 7), got {self.distortion.shape}")
            if not np.any(self.distortion[:, 3:]):
                self.distortion = None

    @property
    def distorted(self) -> bool:
        return self.distortion is not None

    @property
    def lens_coefs(self) -> LensDLT:
        """The coefficients with each camera's lens model attached: what the tracker, the overlay
        and the exports project and reconstruct with (labrig.geometry.dlt honours it)."""
        return LensDLT(self.coefs, self.distortion)

    def project(self, xyz: np.ndarray) -> np.ndarray:
        """(..., C, 2) pixels of world points (..., 3), through each camera's lens model."""
        return dlt.project(self.lens_coefs, xyz)

    def undistort(self, uv: np.ndarray) -> np.ndarray:
        """(..., C, 2) observed pixels -> the ideal DLT pixels (identity for a plain DLT)."""
        return undistort_cameras(self.lens_coefs, uv)

    def reconstruct(self, uv: np.ndarray, min_cameras: int = 2) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixels (..., C, 2), NaN where unseen -> (xyz (..., 3), residual (...,), reprojection error (..., C)),
        through each camera's lens model (undistorted pixels into the DLT; errors in observed pixels)."""
        return dlt.reconstruct(self.lens_coefs, uv, min_cameras=min_cameras)

    @property
    def n_cameras(self) -> int:
        return int(self.coefs.shape[0])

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

    def subset(self, cameras: list[str]) -> RigCalibration:
        idx = [self.index(c) for c in cameras]
        return dataclasses.replace(
            self, coefs=self.coefs[idx], camera_names=[self.camera_names[i] for i in idx],
            sides=[self.camera_sides[i] for i in idx],
            rms=None if self.rms is None else self.rms[idx],
            distortion=None if self.distortion is None else self.distortion[idx],
            marker_residuals=None if self.marker_residuals is None else self.marker_residuals[idx])

    # --- geometry of the rig
    @property
    def camera_sides(self) -> list[str]:
        """The side of the animal each camera sees (the one place code reads it from)."""
        return list(self.sides or default_camera_sides(self.n_cameras))

    def cameras_on(self, side: str) -> list[int]:
        """Indices of the cameras that see *side* ("right" or "left")."""
        if side not in SIDES:
            raise CalibrationError(f"unknown side {side!r}; expected one of {SIDES}")
        return [i for i, s in enumerate(self.camera_sides) if s == side]

    def pairs(self) -> list[tuple[int, int]]:
        """Camera pairs that see the same side (the stereo pairs a paw is reconstructed from)."""
        out = []
        for side in SIDES:
            cams = self.cameras_on(side)
            out += [(a, b) for k, a in enumerate(cams) for b in cams[k + 1:]]
        return out

    # --- plain-dict form, used by the HDF5 trial layout and calibration.json ---
    def to_dict(self) -> dict:
        d = {"coefs": self.coefs.tolist(), "camera_names": list(self.camera_names),
             "image_size": list(self.image_size), "created": self.created,
             "source": self.source, "origin": self.origin, "pixel_base": 0, "sides": self.camera_sides,
             "gates": self.gates, "override": self.override}
        for k in ("object_points", "rms", "marker_residuals", "distortion"):
            v = getattr(self, k)
            d[k] = None if v is None else np.asarray(v, dtype=float).tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> RigCalibration:
        try:
            kw = {k: d[k] for k in ("coefs", "camera_names", "image_size")}
        except KeyError as exc:
            raise CalibrationError(f"calibration record lacks field {exc.args[0]!r}") from exc
        for k in ("created", "source", "sides", "gates", "override"):
            if d.get(k) is not None:
                kw[k] = d[k]
        for k in ("object_points", "rms", "marker_residuals", "distortion"):
            if d.get(k) is not None:
                kw[k] = np.asarray(d[k], dtype=float)
        if d.get("origin", "upper-left") != "upper-left":
            raise CalibrationError("stored calibration is not in labrig's upper-left convention")
        return cls(**kw)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, allow_nan=True)

    @classmethod
    def from_json(cls, text: str) -> RigCalibration:
        try:
            return cls.from_dict(json.loads(text))
        except json.JSONDecodeError as exc:
            raise CalibrationError(f"calibration JSON is malformed: {exc}") from exc
