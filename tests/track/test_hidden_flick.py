"""A hind paw that flicks while hidden in one camera keeps the other camera's view of it (issue 12, minor errors).

Tuning black-green-walk seed 1, frames 81-85: the left hind paw flicks forward and up behind the body edge.
Camera 2 loses its tip for three frames; camera 3 sees it at frames 82 and 84 (the view at 82 is refused: it
lies nearer the far front paw's projection than the paw's own prediction). At 84 the one-camera view places
the paw on camera 3's ray and camera 2's point is remapped from it (7.5 px off the hidden tip). The gap
filling used to replace that point by the curve between camera 2's detections at 81 and 85, which knows
nothing of the flick: 19-36 px off, a minor error; the kept point bends the curve over 82-83 (13, 9 px). A hind paw is not tucked under the body, so its one view
is of the whole paw, and its remapped points are now kept (params.keep_remapped_hind; the front paws' are
not: one of theirs is often a paw partly seen, and keeping those doubled the tuning gallops' minor errors).
"""
from __future__ import annotations

import numpy as np

from labrig.store.tracks import STATUS

from .hidden import replay_start


def _track(params):
    rig, run = replay_start("black-green-walk", 1, 90, params, finish=True)
    return run, np.linalg.norm(run.xy[81:86, 2, 3] - rig.truth.uv[81:86, 2, 3], axis=-1)


def test_a_hidden_hind_paw_flick_keeps_the_remapped_points():
    run, err = _track(None)
    assert np.all(err <= 15.0), np.round(err, 1)
    assert STATUS["remapped"] in run.status[82:85, 2, 3]
    _, err_off = _track({"keep_remapped_hind": False})
    assert np.max(err_off) > 15.0, np.round(err_off, 1)          # the curve over the flick: a minor error
