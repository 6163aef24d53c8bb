"""The user's names for the calibration balls: one id per ball, per camera (no Textual here).

``seeds`` is (C, M, 2) px, NaN where marker M is not named in camera C. A name is
where the user put it (the detected ball's centre when the click was on one); naming a
ball that already carries another id moves the id, so a ball never has two.
"""
from __future__ import annotations

import numpy as np

SNAP_CELLS = 1.5      # a click names the detected ball within this many cells of it ...
SNAP_MIN_PX = 4.0     # ... or this many pixels, whichever is larger


def reach(scale: float) -> float:
    """How far (px) a click at this zoom (cells per px) reaches a ball."""
    return max(SNAP_MIN_PX, SNAP_CELLS / scale)


class MarkerNames:
    def __init__(self, n_cameras: int, n_markers: int) -> None:
        self.seeds = np.full((n_cameras, n_markers, 2), np.nan)

    def count(self, cam: int) -> int:
        return int(np.isfinite(self.seeds[cam, :, 0]).sum())

    def at(self, cam: int, x: float, y: float, radius: float) -> int | None:
        """The id named nearest (x, y) in this camera, if within ``radius`` px."""
        d = np.hypot(self.seeds[cam, :, 0] - x, self.seeds[cam, :, 1] - y)
        if not np.isfinite(d).any():
            return None
        m = int(np.nanargmin(d))
        return m if d[m] <= radius else None

    def name(self, cam: int, marker: int, x: float, y: float, dets: np.ndarray, radius: float) -> int:
        """Name the ball at (x, y) (the detected centre within ``radius``, else the point) ``marker``.

        Returns the next unnamed id after ``marker`` (wrapping), or ``marker`` when all are named.
        """
        if len(dets):
            d = np.hypot(dets[:, 0] - x, dets[:, 1] - y)
            k = int(np.argmin(d))
            if d[k] <= radius:
                x, y = dets[k]
        other = self.at(cam, x, y, radius)
        if other is not None and other != marker:       # one id per ball: the ball changes its id
            self.seeds[cam, other] = np.nan
        self.seeds[cam, marker] = (x, y)
        free = [i for i in range(self.seeds.shape[1]) if not np.isfinite(self.seeds[cam, i, 0])]
        return next((i for i in free if i > marker), free[0] if free else marker)

    def unname(self, cam: int, marker: int, cursor: tuple[float, float] | None, radius: float) -> int:
        """Unname the ball under ``cursor`` (else ``marker``); the id unnamed."""
        m = self.at(cam, *cursor, radius) if cursor is not None else None
        m = marker if m is None else m
        self.seeds[cam, m] = np.nan
        return m
