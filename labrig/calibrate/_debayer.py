"""Private Bayer -> RGB mapping for calibration images.

Temporary: labrig/acquire/debayer.py (owned by the acquisition part) will
provide ``debayer(raw, pattern)``; :func:`debayer` uses it when it exists
and falls back to this mapping otherwise.

OpenCV names a Bayer code by the 2x2 block starting at row 1, column 1 (the
second row and column), not at the origin: an RGGB sensor (R at row 0,
col 0) is ``COLOR_BayerBG2RGB``.
"""
from __future__ import annotations

import cv2
import numpy as np

from labrig.conventions import BAYER_PATTERNS
from labrig.errors import CalibrationError

_CV_CODES = {"RGGB": cv2.COLOR_BayerBG2RGB, "BGGR": cv2.COLOR_BayerRG2RGB,
             "GRBG": cv2.COLOR_BayerGB2RGB, "GBRG": cv2.COLOR_BayerGR2RGB}


def debayer(raw: np.ndarray, pattern: str) -> np.ndarray:
    """(H, W, 3) u8 RGB from an (H, W) u8 Bayer mosaic with the given sensor pattern."""
    if pattern not in BAYER_PATTERNS:
        raise CalibrationError(f"unknown Bayer pattern {pattern!r}; expected one of {', '.join(BAYER_PATTERNS)}")
    raw = np.asarray(raw)
    if raw.ndim != 2 or raw.dtype != np.uint8:
        raise CalibrationError(f"a Bayer image must be 2D uint8, got {raw.shape} {raw.dtype}")
    try:
        from labrig.acquire.debayer import debayer as shared
    except ImportError:
        return cv2.cvtColor(np.ascontiguousarray(raw), _CV_CODES[pattern])
    return shared(raw, pattern)
