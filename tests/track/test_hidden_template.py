"""A paw hidden in both cameras does not follow a stride template that leaves its track's last step
(labrig.track.spline_guide, ``hidden_template_px``).

Found on the tuning family agouti-green-gallop (seed 1): the right front paw hides in both right cameras at
lift-off, frames 21-26 (the first stride: no own stride to repeat, no swing partner). The template fitted on
the short history before it swung the paw 4.7 mm ahead in the first hidden frame and 12 mm by the sixth; the
paw, visible again from frame 27, was not found until frame 32, and meanwhile the left front paw's track, hidden
too, took its blob (seen under the body in the left cameras: 42 px off its own tip at frames 28-30).
"""
import numpy as np

from labrig.track.params import TrackParams

from .hidden import hidden_swing


def _centres(h, params):
    truth, paw, hide, cams, run = h.truth, h.paw, h.hide, h.cams, h.run
    guide, kf, lateral = h.predictors(params)
    ahead = []
    for k in range(1, 7):
        centre = {(c, paw): truth.uv[hide - 1, c, paw].copy() for c in cams}
        guide.hidden(run, hide + k, cams, paw, k, kf, lateral, {paw: kf.position}, centre)
        ahead.append([float(np.hypot(*(centre[c, paw] - truth.uv[hide + k, c, paw]))) for c in cams])
    return [guide.hidden_fits[c, paw] for c in cams], np.array(ahead)


def test_a_template_that_leaves_the_last_step_is_not_followed():
    h = hidden_swing("agouti-green-gallop", 1, 30, 0, 21, with_3d=False)    # a tuning family; front right
    fits, _ = _centres(h, TrackParams())
    assert fits == [None, None]                      # the Kalman filter coasts instead (before: the template)
    fits, off = _centres(h, TrackParams(hidden_template_px=None))
    assert all(f is not None for f in fits)
    assert off[0].min() > 15.0 and off[-1].min() > 60.0     # the unchecked template: 21 px ahead, then 73
