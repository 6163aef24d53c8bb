"""One ball looked for where the camera predicts it: the outline, or the lit ball's model.

Why this module exists: labrig.calibrate.finding looks for every marker at its predicted position and
size; what counts as the ball there (the outline fit of labrig.calibrate.ball_finder, or, where that
outline is smaller than predicted, a lit cap, the model of the lit ball of labrig.calibrate.shading)
and whether its size agrees with the prediction are decided here, apart from the search's bookkeeping.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.calibrate.ball_finder import SIZED, Ball, find_ball
from labrig.calibrate.shading import fit_lit_ball

RADIUS_TOL = 0.10
"""A found outline must be within 10% of the predicted radius: a partly hidden ball's
outline fit is smaller or larger (tuning scenes 10-15: at 8% 94% of whole balls pass, 2% of them
off by > 1 px; 41% of partly hidden ones are rejected; 5% rejects 9% of whole balls)."""
RADIUS_TOL_PX = 0.8
"""... or within 0.8 px: a 6-8 px ball's blurred outline is measured to +-0.5 px (at 10% tuning scenes
5 and 13 lost about half their balls, found at 0.8-0.9 of the predicted radius); from 16 px on, 10% rules."""


def size_ok(found: float, predicted: float) -> bool:
    """A found outline's radius agrees with the predicted one (RADIUS_TOL, RADIUS_TOL_PX)."""
    return abs(found - predicted) <= max(RADIUS_TOL * predicted, RADIUS_TOL_PX)


MODEL_RMS = 0.08
"""A lit-ball model fit is a ball when its misfit (grey levels RMS) is below 8% of the ball's contrast."""
MODEL_BELOW = 1.0 - SIZED
"""The model is tried where the outline found is smaller than 0.9 of the predicted radius (lit caps:
0.7-0.87 of it; half of all balls are a little smaller than predicted, and the model costs ~0.2 s): where
ball_finder.SIZED stops calling an outline the predicted size; at 0.92 the model replaced outlines of white
balls at 0.915 of it, 0.02 px from their centres, with fits 2 px off (tuning scene 46 cam 0)."""
MODEL_GROW = 1.3
"""The lit-ball model's radius may be up to 1.3x the predicted one (the prediction itself rests on outlines)."""
MODEL_MOVE = 0.12
"""The model's centre replaces the outline's when they are more than 0.12 (predicted) radius apart (a lit cap's
centre is 0.2-0.5 radius off the ball's; on evenly lit balls the two agree within ~0.05 radius)."""


def look(img: np.ndarray, p, r: float, search: float) -> Ball:
    """The ball of radius about r near p: the outline fit, and where that finds an outline smaller
    than predicted, the model of the lit, blurred ball (labrig.calibrate.shading.fit_lit_ball).

    A ball lit from one side in dim light on a dark column shows a lit cap: a round outline
    smaller than the ball, with a strong edge at the terminator, off the ball's centre toward
    the light (tuning scene 1735: 0.7-0.86 of the radius, 1-2.5 px off at 7 and 12 px). At 12 px
    the radius check rejected it; at 7 px the size from the seeds was itself 0.83-0.92 of the
    ball and the caps passed, 1.6-2.5 px off. A circle of the known radius through the dim rim
    was still ~1.6 px off at 7 px; the model has the cap and the ball's dim rest, and put the
    same balls 0.02-0.3 px from their centres."""
    b = find_ball(img, p, r, search, radius_sd=0.12)
    if b.status != "ok" or b.radius >= MODEL_BELOW * r or np.linalg.norm(b.centre - p) > search + 0.5 * r:
        return b
    f = fit_lit_ball(img, p, r, span=max(search, 1.5), grow=MODEL_GROW)
    if np.linalg.norm(f.centre - b.centre) <= MODEL_MOVE * r:
        return b                                  # the model agrees with the outline
    if f.ok and f.rms <= MODEL_RMS * f.contrast:
        return dataclasses.replace(b, centre=f.centre, radius=f.radius, by_model=True)
    # a small outline the model does not explain either (low-contrast balls: tuning scene 3 at 7 px,
    # misfit 10-30% of the contrast, the model's centre 1-2.5 px off): the outline, as before; not
    # using them lost 20% of the balls of two cameras
    return b
