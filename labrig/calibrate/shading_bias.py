"""The outline finder's shading bias taken off the found centres: the camera's, or a ball's own.

A ball lit from one side changes brightness steeply just inside its rim, and once blurred the
outline fit puts the lit edge a little inside (labrig.calibrate.shading models it); the offset is
mostly the camera's (its balls share the light), but a ball's background can change it
(:func:`take_off_shading`). Split from labrig.calibrate.finding, which calls it once the outlines
of a camera's balls are found.
"""
from __future__ import annotations

import numpy as np

from labrig.calibrate.marker_state import Markers
from labrig.calibrate.shading import shading_offset
from labrig.geometry.fit import MIN_MARKERS


OWN_MISFIT = 0.5
"""A ball's own shading offset needs its model to fit within this share of the ball's contrast (grey
levels RMS): a ball the model does not explain (tuning scene 4 cam 1: partly hidden but its outline all
round, misfit 0.85 of the contrast, its own offset 0.7 px wrong) gets the camera's."""


OWN_APART = 0.15
"""... and to lie this far (px) from the camera's median: closer, it is the models' own scatter (all-round
balls of tuning scenes 1, 2, 4, 6, 7 and 8-9 at 40-45 px: 0.02-0.04 px median, 90% within 0.09 px; taken
as it was, it cost 3 of scene 8's 4 cameras at 40 px ~0.003 px and scene 1 cam 0 0.025 -> 0.033 px)."""


def take_off_shading(img: np.ndarray, mk: Markers, outline: np.ndarray) -> None:
    """Each outline centre less the outline finder's shading bias (labrig.calibrate.shading.shading_offset).

    The bias is mostly the camera's (its balls share the light), so a ball gets the median of the
    balls' offsets, which keeps one ball's model misfit (a column behind it, a hard-edged render,
    a part hidden) out. But it is also the ball's background's: tuning scene 3 (blue balls lit from
    behind, 23-30 px), cams 0 and 3: a thin lit crescent on one rim; where the ball stands in front of
    the blue background the crescent's outer edge is faint and the outline takes its inner edge, the
    centre 0.5-1 px toward the dark side; in front of a black column the rim is clear and there is no
    bias. The camera's median (0.04 px) missed 9 whole balls by 0.5-1 px; each ball's own model
    predicted its offset to 0.05-0.2 px. So a ball whose outline was found all round (Ball.all_round:
    nothing hides or merges with its rim, where the model has the whole ball) and whose model fits it
    (OWN_MISFIT) gets its own offset (tuning scenes 1-4, 6-7, 8-9 at 40-45 px and 3, 6 with the lens:
    whole balls > 0.4 px off 51 -> 42, true-marker RMS of scene 3's cams 0.38/0.19/0.10/0.20 ->
    0.25/0.16/0.10/0.14 px; at 6-8 px, where balls never qualify, own offsets were worse as often as
    better)."""
    idx = np.flatnonzero(outline)
    fits = [shading_offset(img, mk.uv[m], mk.radius[m]) for m in idx]
    offsets = np.array([f.offset for f in fits if f.ok])
    if len(offsets) < MIN_MARKERS:
        return
    camera = np.median(offsets, axis=0)
    for m, f in zip(idx, fits):
        own = (f.ok and mk.all_round[m] and f.rms <= OWN_MISFIT * f.contrast
               and np.linalg.norm(f.offset - camera) > OWN_APART)
        mk.uv[m] -= f.offset if own else camera
