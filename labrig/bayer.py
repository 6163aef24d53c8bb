"""Debayer raw 8-bit sensor mosaics to RGB with OpenCV, with the Bayer naming trap handled once.

OpenCV names its Bayer conversion codes after the 2x2 block that starts at
the *second* row and column, not the sensor's top-left block. An RGGB sensor
(top-left R G / G B) therefore needs ``COLOR_BayerBG2RGB``; using
``COLOR_BayerRG2RGB`` silently swaps red and blue (see
docs/../shared/reference/performance-floors.md). :data:`OPENCV_CODES` is the
only place that mapping lives; ``tests/acquire/test_debayer.py`` checks it
against a known colour target.

``mosaic`` (the inverse sampling, pure numpy) exists so tests and the
simulator can build exact Bayer images from RGB.
"""
from __future__ import annotations

import cv2
import numpy as np

from labrig.conventions import BAYER_PATTERNS

# sensor pattern (top-left 2x2, row-major) -> OpenCV code
OPENCV_CODES: dict[str, int] = {
    "RGGB": cv2.COLOR_BayerBG2RGB,
    "BGGR": cv2.COLOR_BayerRG2RGB,
    "GRBG": cv2.COLOR_BayerGB2RGB,
    "GBRG": cv2.COLOR_BayerGR2RGB,
}
OPENCV_CODES_EA: dict[str, int] = {
    "RGGB": cv2.COLOR_BayerBG2RGB_EA,
    "BGGR": cv2.COLOR_BayerRG2RGB_EA,
    "GRBG": cv2.COLOR_BayerGB2RGB_EA,
    "GBRG": cv2.COLOR_BayerGR2RGB_EA,
}
_METHODS = {"bilinear": OPENCV_CODES, "edge_aware": OPENCV_CODES_EA}
_CHANNEL = {"R": 0, "G": 1, "B": 2}


def _check_pattern(pattern: str) -> str:
    if pattern not in BAYER_PATTERNS:
        raise ValueError(f"unknown Bayer pattern {pattern!r}; expected one of {', '.join(BAYER_PATTERNS)}")
    return pattern


def debayer(raw: np.ndarray, pattern: str, out: np.ndarray | None = None,
            method: str = "edge_aware") -> np.ndarray:
    """(H, W) uint8 mosaic with sensor *pattern* -> (H, W, 3) uint8 RGB.

    Edge-aware by default: it costs what bilinear costs (0.4-0.65 ms for 2048x700
    here) and bilinear's colour fringes at the paw's edges change the hue features
    the tracker reads: on the simulated rig (seed 2, frames 560-830, the fastest
    running) bilinear frames gave 7 major tracking errors, edge-aware 1, the clean
    scene 0.

    *out*, when given, must be a C-contiguous (H, W, 3) uint8 array and is filled in place.
    """
    _check_pattern(pattern)
    if method not in _METHODS:
        raise ValueError(f"unknown debayer method {method!r}; expected one of {sorted(_METHODS)}")
    raw = np.asarray(raw)
    if raw.ndim != 2 or raw.dtype != np.uint8:
        raise ValueError(f"raw frame must be a 2-D uint8 array, got {raw.shape} {raw.dtype}")
    h, w = raw.shape
    if h < 2 or w < 2 or h % 2 or w % 2:
        raise ValueError(f"raw frame {w}x{h} must have even width and height >= 2 (whole Bayer cells)")
    code = _METHODS[method][pattern]
    if out is None:
        return cv2.cvtColor(raw, code)
    if out.shape != (h, w, 3) or out.dtype != np.uint8 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous ({h}, {w}, 3) uint8 array, got {out.shape} {out.dtype}")
    cv2.cvtColor(raw, code, dst=out)
    return out


def mosaic(rgb: np.ndarray, pattern: str) -> np.ndarray:
    """(H, W, 3) RGB -> (H, W) Bayer mosaic as a sensor with *pattern* would sample it."""
    _check_pattern(pattern)
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be (H, W, 3), got {rgb.shape}")
    h, w, _ = rgb.shape
    if h % 2 or w % 2:
        raise ValueError(f"image {w}x{h} must have even width and height")
    out = np.empty((h, w), dtype=rgb.dtype)
    for k, colour in enumerate(pattern):
        dy, dx = divmod(k, 2)
        out[dy::2, dx::2] = rgb[dy::2, dx::2, _CHANNEL[colour]]
    return out


def pattern_after_offset(pattern: str, offset_x: int, offset_y: int) -> str:
    """The Bayer pattern seen by an ROI starting at (offset_x, offset_y) of a *pattern* sensor."""
    _check_pattern(pattern)
    grid = [[pattern[0], pattern[1]], [pattern[2], pattern[3]]]
    ox, oy = offset_x % 2, offset_y % 2
    return "".join(grid[(oy + dy) % 2][(ox + dx) % 2] for dy in (0, 1) for dx in (0, 1))


def half_size_rgb(raw: np.ndarray, pattern: str) -> np.ndarray:
    """Cheap (H/2, W/2, 3) colour image, one pixel per Bayer cell (for previews, not for trials)."""
    _check_pattern(pattern)
    h, w = raw.shape
    out = np.empty((h // 2, w // 2, 3), np.uint8)
    greens = []
    for k, colour in enumerate(pattern):
        dy, dx = divmod(k, 2)
        plane = raw[dy:h - (h % 2):2, dx:w - (w % 2):2]
        if colour == "G":
            greens.append(plane)
        else:
            out[..., _CHANNEL[colour]] = plane
    out[..., 1] = ((greens[0].astype(np.uint16) + greens[1]) // 2).astype(np.uint8)
    return out
