"""The tracking result as data: :class:`TrackingRun` and the per-frame status codes.

A tracking run is what the tracker (labrig.track) produces and what the trial
file stores beside the raw frames (labrig.store.trial.write_tracking_run), the TUI
shows and the exporters write. It is plain arrays plus metadata, no I/O.

Shapes: F frames, C cameras, P = 4 paws in labrig.conventions.PAWS order.
Pixels are labrig's (0-based, upper-left origin, y down); world is mm.
"""
from __future__ import annotations

import dataclasses
import datetime as _dt

import numpy as np

from labrig.conventions import PAWS
from labrig.errors import TrackingError

STATUS: dict[str, int] = {"lost": 0, "detected": 1, "predicted": 2, "remapped": 3,
                          "corrected": 4, "missing_frame": 5,
                          "interpolated": 6}
"""Per frame, camera and paw: how the 2D position was obtained."""

STATUS_NAMES: dict[int, str] = {v: k for k, v in STATUS.items()}


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


@dataclasses.dataclass
class TrackingRun:
    xy: np.ndarray            # (F, C, P, 2) f32, NaN = no position
    status: np.ndarray        # (F, C, P) u8, STATUS codes
    score: np.ndarray         # (F, C, P) f32 fusion score of the chosen superpixel (lower = better)
    xyz: np.ndarray           # (F, P, 3) f32 mm, NaN = not reconstructed
    residual: np.ndarray      # (F, P) f32 DLT residual (px)
    reproj: np.ndarray        # (F, P, C) f32 per-camera reprojection error (px)
    events: list = dataclasses.field(default_factory=list)   # dict(frame, camera, kind, paws, detail)
    method: str = "full"
    params: dict = dataclasses.field(default_factory=dict)
    camera_names: list = dataclasses.field(default_factory=list)
    runtime_s: float = 0.0
    labrig_version: str = ""
    created: str = dataclasses.field(default_factory=_now)
    parent: str | None = None
    note: str = ""

    def __post_init__(self) -> None:
        self.xy = np.asarray(self.xy, dtype=np.float32)
        self.status = np.asarray(self.status, dtype=np.uint8)
        self.score = np.asarray(self.score, dtype=np.float32)
        self.xyz = np.asarray(self.xyz, dtype=np.float32)
        self.residual = np.asarray(self.residual, dtype=np.float32)
        self.reproj = np.asarray(self.reproj, dtype=np.float32)
        if self.xy.ndim != 4 or self.xy.shape[2:] != (len(PAWS), 2):
            raise TrackingError(f"xy must be (F, C, {len(PAWS)}, 2), got {self.xy.shape}")
        F, C = self.xy.shape[:2]
        expect = {"status": (F, C, len(PAWS)), "score": (F, C, len(PAWS)),
                  "xyz": (F, len(PAWS), 3), "residual": (F, len(PAWS)),
                  "reproj": (F, len(PAWS), C)}
        for name, shape in expect.items():
            if getattr(self, name).shape != shape:
                raise TrackingError(f"{name} must have shape {shape}, got {getattr(self, name).shape}")
        if self.camera_names and len(self.camera_names) != C:
            raise TrackingError(f"{len(self.camera_names)} camera names for {C} cameras")
        bad = set(np.unique(self.status).tolist()) - set(STATUS.values())
        if bad:
            raise TrackingError(f"unknown status codes {sorted(bad)}")
        self.camera_names = list(self.camera_names)
        self.events = list(self.events)

    @classmethod
    def empty(cls, n_frames: int, n_cameras: int, **meta) -> "TrackingRun":
        """A run with no positions yet (all NaN, status lost)."""
        P = len(PAWS)
        return cls(xy=np.full((n_frames, n_cameras, P, 2), np.nan, np.float32),
                   status=np.zeros((n_frames, n_cameras, P), np.uint8),
                   score=np.full((n_frames, n_cameras, P), np.nan, np.float32),
                   xyz=np.full((n_frames, P, 3), np.nan, np.float32),
                   residual=np.full((n_frames, P), np.nan, np.float32),
                   reproj=np.full((n_frames, P, n_cameras), np.nan, np.float32), **meta)

    @property
    def n_frames(self) -> int:
        return self.xy.shape[0]

    @property
    def n_cameras(self) -> int:
        return self.xy.shape[1]

    def status_counts(self) -> dict[str, int]:
        """How many (frame, camera, paw) cells have each status."""
        return {name: int((self.status == code).sum()) for name, code in STATUS.items()}
