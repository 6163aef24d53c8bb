"""The simulated camera sensor: Bayer colour filter mosaic and read noise.

Why this module exists: the real cameras deliver 8-bit Bayer mosaics, so the
simulated ones must too, with a configurable pattern (the debayer step and
its pitfalls - see performance-floors.md - are tested against this). Noise is
drawn once into a bank larger than a frame and each frame takes a slice at an
offset chosen from (seed, camera, frame): per-frame noise is deterministic
and costs two saturating uint8 operations instead of a fresh Gaussian draw.
"""
from __future__ import annotations

import cv2
import numpy as np

from labrig.conventions import BAYER_PATTERNS

_CHANNEL = {"R": 0, "G": 1, "B": 2}


def check_pattern(pattern: str) -> str:
    if pattern not in BAYER_PATTERNS:
        raise ValueError(f"unknown Bayer pattern {pattern!r}; expected one of {', '.join(BAYER_PATTERNS)}")
    return pattern


def mosaic(rgb: np.ndarray, pattern: str = "RGGB") -> np.ndarray:
    """(H, W) u8 Bayer mosaic of an RGB image; pattern names the 2x2 block at (0, 0), row-major."""
    check_pattern(pattern)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"mosaic needs an (H, W, 3) image, got {rgb.shape}")
    out = np.empty(rgb.shape[:2], np.uint8)
    for k, (dy, dx) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
        out[dy::2, dx::2] = rgb[dy::2, dx::2, _CHANNEL[pattern[k]]]
    return out


def channel_of(pattern: str, y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Colour channel index (0 R, 1 G, 2 B) that the sensor samples at pixel (y, x)."""
    lut = np.array([_CHANNEL[c] for c in check_pattern(pattern)])
    return lut[(np.asarray(y) % 2) * 2 + (np.asarray(x) % 2)]


class NoiseBank:
    """Gaussian read noise (sigma in DN), pre-drawn; ``apply`` adds a frame's slice in place."""

    PAD = 1 << 17

    def __init__(self, rng: np.random.Generator, n_pixels: int, sigma: float):
        if sigma < 0:
            raise ValueError(f"noise sigma must be >= 0, got {sigma}")
        self.sigma = float(sigma)
        self.n = int(n_pixels)
        if self.sigma == 0:
            self.pos = self.neg = None
            return
        noise = np.rint(rng.normal(0.0, self.sigma, self.n + self.PAD)).clip(-255, 255).astype(np.int16)
        self.pos = np.clip(noise, 0, 255).astype(np.uint8)
        self.neg = np.clip(-noise, 0, 255).astype(np.uint8)

    def apply(self, raw: np.ndarray, offset: int) -> np.ndarray:
        """raw (H, W) u8 -> raw + noise (saturating), in place; offset in [0, PAD)."""
        if self.pos is None:
            return raw
        if raw.size != self.n:
            raise ValueError(f"noise bank is for {self.n} pixels, frame has {raw.size}")
        o = int(offset) % self.PAD
        flat = raw.reshape(-1)
        cv2.add(flat, self.pos[o:o + self.n], dst=flat)
        cv2.subtract(flat, self.neg[o:o + self.n], dst=flat)
        return raw
