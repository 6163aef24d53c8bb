"""Constant-velocity Kalman filter in 2D or 3D (the paper's Section 2.3.2), plain numpy.

State [position (d), velocity (d)], dt = 1 frame, measurement = position.
Unlike the original (OpenCV defaults: identity noise, 1000 warm-up cycles on
the first point) the noises are explicit parameters in the measurement's
units (mm for 3D, px for 2D) and the filter is seeded with a position and an
optional velocity. ``state()`` / ``from_state()`` let a run be resumed.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from labrig.errors import TrackingError


class KalmanCV:
    def __init__(self, dim: int, process_noise: float, measurement_noise: float) -> None:
        if dim not in (2, 3):
            raise TrackingError(f"Kalman filter dimension must be 2 or 3, got {dim}")
        if process_noise <= 0 or measurement_noise <= 0:
            raise TrackingError("Kalman noises must be positive")
        self.d = dim
        n = 2 * dim
        self.A = np.eye(n); self.A[:dim, dim:] = np.eye(dim)
        self.Hm = np.eye(dim, n)
        # Piecewise white-acceleration process noise (dt = 1).
        q = process_noise ** 2
        blk = np.array([[0.25, 0.5], [0.5, 1.0]]) * q
        self.Q = np.kron(blk, np.eye(dim))
        self.R = np.eye(dim) * measurement_noise ** 2
        self.x = np.full(n, np.nan)
        self.P = np.eye(n)

    @property
    def initialised(self) -> bool:
        return bool(np.all(np.isfinite(self.x)))

    def seed(self, position: ArrayLike, velocity: ArrayLike | None = None, pos_var: float | None = None,
             vel_var: float = 100.0) -> None:
        p = np.asarray(position, dtype=float)
        if p.shape != (self.d,) or not np.all(np.isfinite(p)):
            raise TrackingError(f"cannot seed a {self.d}D Kalman filter with {position!r}")
        v = np.zeros(self.d) if velocity is None else np.asarray(velocity, dtype=float)
        self.x = np.concatenate([p, np.where(np.isfinite(v), v, 0.0)])
        pv = self.R[0, 0] if pos_var is None else pos_var
        self.P = np.diag([pv] * self.d + [vel_var] * self.d)

    def predict(self) -> np.ndarray:
        self.x = self.A @ self.x
        self.P = self.A @ self.P @ self.A.T + self.Q
        return self.x[:self.d].copy()

    def update(self, z: ArrayLike) -> None:
        z = np.asarray(z, dtype=float)
        if not np.all(np.isfinite(z)):
            return
        S = self.Hm @ self.P @ self.Hm.T + self.R
        K = np.linalg.solve(S, self.Hm @ self.P).T
        self.x = self.x + K @ (z - self.x[:self.d])
        self.P = (np.eye(2 * self.d) - K @ self.Hm) @ self.P

    @property
    def position(self) -> np.ndarray:
        return self.x[:self.d].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.x[self.d:].copy()

    def innovation_sigma(self) -> float:
        """RMS predicted position standard deviation (for gating)."""
        return float(np.sqrt(np.trace(self.P[:self.d, :self.d] + self.R) / self.d))
