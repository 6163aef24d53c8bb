"""The paw's pixels under shading: a darker pixel of the paw's colour is still the paw's (issue 12, part 2).

Why this module exists: the learned appearance (labrig.track.appearance) tells a
paw pixel by its distance to the clicked paws' colour in (red - green,
green - blue, brightness). Directional light darkens one side of a paw
(down to ~0.4 of its lit brightness at the outline, on the simulator's
families), and those pixels fall outside ``pixel_max``: the paw's outline then
lacks its shaded side, and the tip (the bottom of the outline under its
centroid, labrig.track.features.outline_bottom) moves toward the light. On
the tuning family black-green-walk, seed 3 (light from the left at 0.26),
every camera-paw's mean dx was -1.8 to -4.9 px. Shading multiplies a
surface's red, green and blue alike, so a pixel darker than the paw's mean is
scaled back to the paw's brightness before its distance is taken (by at most
``1 / SHADE_MIN``); brighter pixels are measured as they are. Fur, legs and
belts keep their own chroma when scaled, so they stay out.

:class:`ShadeTolerant` is the learned :class:`Appearance` with that pixel test;
the tracker hands it to detection (``TrackParams.shade_tolerant``). Its
stored form (``to_dict``) is the appearance's own.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.track.appearance import Appearance

SHADE_MIN = 0.4          # darkest shading undone: a pixel below this share of the paw's brightness is not paw


@dataclasses.dataclass(frozen=True)
class ShadeTolerant(Appearance):
    """An :class:`Appearance` whose pixel test undoes shading (module docstring)."""

    def pixels(self, r: np.ndarray, g: np.ndarray, b: np.ndarray) -> np.ndarray:
        r = np.asarray(r, np.float32); g = np.asarray(g, np.float32); b = np.asarray(b, np.float32)
        level = (r + g + b) * np.float32(1.0 / (3.0 * max(float(self.mean[2]), 1.0)))
        s = np.clip(level, np.float32(SHADE_MIN), np.float32(1.0))
        return (level >= SHADE_MIN) & (self.distance(r / s, g / s, b / s) <= self.pixel_max)


def shade_tolerant(appearance: Appearance | None) -> Appearance | None:
    """The same model with the shading-tolerant pixel test (None stays None)."""
    if appearance is None or isinstance(appearance, ShadeTolerant):
        return appearance
    return ShadeTolerant(**{f.name: getattr(appearance, f.name) for f in dataclasses.fields(appearance)})
