"""Bayer -> RGB for calibration images, via the shared labrig.bayer.

The one Bayer-code mapping of labrig lives in labrig/bayer.py
(OpenCV names its codes by the 2x2 block at row 1, col 1, so an RGGB
sensor is COLOR_BayerBG2RGB). This wrapper only turns its ValueError into
the CalibrationError the calibration commands report.
"""
from __future__ import annotations

import numpy as np

from labrig.bayer import debayer as _shared_debayer
from labrig.errors import CalibrationError


def debayer(raw: np.ndarray, pattern: str) -> np.ndarray:
    """(H, W, 3) u8 RGB from an (H, W) u8 Bayer mosaic with the given sensor pattern."""
    try:
        return _shared_debayer(raw, pattern)
    except ValueError as exc:
        raise CalibrationError(f"cannot debayer calibration image: {exc}") from exc
