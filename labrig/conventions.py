"""Names and conventions every part of labrig shares.

Image coordinates: 0-based pixel centres, origin at the upper-left corner,
x to the right, y down (OpenCV's). Other conventions (lower-left origin,
1-based MATLAB pixels) exist only at import/export boundaries.

World coordinates (the simulated rig and the Lego object): millimetres,
X along the treadmill in the running direction, Y across the belt
(positive towards the animal's left), Z up from the belt surface.
"""
from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

PAWS: tuple[str, ...] = ("front_right", "hind_right", "front_left", "hind_left")
"""Paw order everywhere (arrays, files, DLTdv pt1..pt4)."""

SIDES: tuple[str, ...] = ("right", "left")

DEFAULT_CAMERA_NAMES: tuple[str, ...] = ("cam1", "cam2", "cam3", "cam4")
DEFAULT_CAMERA_SIDES: tuple[str, ...] = ("right", "right", "left", "left")
"""labrig's camera order: cameras 1 and 2 see the animal's right side, 3 and 4 its left."""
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


def ranges(indices: Iterable[int]) -> str:
    """[0, 1, 2, 5, 7, 8] -> "0-2,5,7-8": how labrig writes a list of pulse numbers
    (trial summaries, `labrig record`, `labrig ls`)."""
    idx = sorted(int(i) for i in indices)
    if not idx:
        return ""
    parts, start, prev = [], idx[0], idx[0]
    for i in idx[1:] + [None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        parts.append(str(start) if start == prev else f"{start}-{prev}")
        if i is not None:
            start = prev = i
    return ",".join(parts)


INIT_PATTERN = "{stem}.init.csv"
"""A trial's initial paw positions live beside it: ``<trial>.init.csv`` ({stem}: the name before .h5)."""


def trial_stem(trial: str | Path) -> str:
    """The trial file's name before ``.h5`` (also for ``.h5.partial``)."""
    name = Path(trial).name
    return name.split(".h5")[0] if ".h5" in name else Path(name).stem


def init_path(trial: str | Path, pattern: str = INIT_PATTERN) -> Path:
    """Where a trial's init file is: *pattern* (``{stem}`` = :func:`trial_stem`) beside the trial."""
    if "{stem}" not in pattern:
        raise ValueError(f"init pattern {pattern!r} must contain {{stem}}")
    p = Path(trial)
    return p.with_name(pattern.format(stem=trial_stem(p)))


def default_camera_sides(n_cameras: int) -> list[str]:
    """The side each of *n_cameras* sees when nothing says otherwise (the one place this is derived).

    Up to four cameras: :data:`DEFAULT_CAMERA_SIDES` in order; more: the first
    half (rounded up) see the right side, the rest the left.
    """
    if n_cameras <= len(DEFAULT_CAMERA_SIDES):
        return list(DEFAULT_CAMERA_SIDES[:n_cameras])
    return ["right" if i < (n_cameras + 1) // 2 else "left" for i in range(n_cameras)]
