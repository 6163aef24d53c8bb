"""Names and conventions every part of labrig shares.

Image coordinates: 0-based pixel centres, origin at the upper-left corner,
x to the right, y down (OpenCV's). Other conventions (lower-left origin,
1-based MATLAB pixels) exist only at import/export boundaries.

World coordinates (the simulated rig and the Lego object): millimetres,
X along the treadmill in the running direction, Y across the belt
(positive towards the animal's left), Z up from the belt surface.
"""
from __future__ import annotations

PAWS: tuple[str, ...] = ("front_right", "hind_right", "front_left", "hind_left")
"""Paw order everywhere (arrays, files, DLTdv pt1..pt4)."""

SIDES: tuple[str, ...] = ("right", "left")

DEFAULT_CAMERA_NAMES: tuple[str, ...] = ("cam1", "cam2", "cam3", "cam4")
DEFAULT_CAMERA_SIDES: tuple[str, ...] = ("right", "right", "left", "left")
"""Cameras 1 and 2 see the animal's right side, 3 and 4 its left (the paper's pairs)."""

BAYER_PATTERNS: tuple[str, ...] = ("RGGB", "BGGR", "GRBG", "GBRG")

IMAGE_ORIGIN = "upper-left"
PIXEL_BASE = 0

SENSOR_WIDTH = 2048
SENSOR_HEIGHT = 700


def paw_side(paw: str) -> str:
    """'right' or 'left' for a paw name."""
    if paw not in PAWS:
        raise ValueError(f"unknown paw {paw!r}; expected one of {', '.join(PAWS)}")
    return paw.rsplit("_", 1)[1]


def paw_is_front(paw: str) -> bool:
    return paw.startswith("front_")
