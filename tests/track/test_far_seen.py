"""A candidate on the other side's paw, resolved at this frame from its own pair, is dropped even when this
paw's window centre has run onto it (labrig.track.priors.drop_far_paws, ``far_seen``).

Traced on the tuning family brown-grey-gallop (seed 1, frames 27-33): the left front paw, hidden in its swing,
was predicted onto the right front paw's blob seen under the body in camera 2; the candidate there was nearer
its window centre than the far paw's projection, so the nearer-the-centre test kept it.
"""
import numpy as np

from labrig.geometry.dlt import project
from labrig.store.tracks import STATUS
from labrig.track.detect import Candidates
from labrig.track.pipeline import TrackingSession
from labrig.track.priors import drop_far_paws
from labrig.track.windows import far_positions, far_seen

from .synth import SynthRig


def _dropped(detected_in: int):
    rig = SynthRig(n_frames=4)
    tr = TrackingSession(rig, rig.init_csv(), method="full", templates=None)._tr
    n = 1
    cams, paws = tr.pairs["right"], tuple(tr.side_paws["right"])
    pred3 = {p: tr.filter3d[p].x[:3].copy() for p in range(4)}
    tr.run.xyz[n, 2] = pred3[2]                                     # front left resolved at frame n ...
    left = tr.pairs["left"]
    tr.run.status[n, left[:detected_in], 2] = STATUS["detected"]    # ... in this many of its cameras
    far_uv = project(tr.coefs[cams[0]], pred3[2])
    centre = {(c, p): project(tr.coefs[c], pred3[p]) for c in cams for p in paws}
    centre[cams[0], paws[0]] = far_uv + 1.0                         # the front right's window ran onto it
    cands = {(c, p): Candidates(np.array([far_uv + 2.0]), np.array([0.1]), np.zeros((1, 3))) for c in cams for p in paws}
    far = far_positions(tr.run, n, paws, pred3)
    drop_far_paws(tr.coefs, cams, paws, cands, centre, far, tr.params.far_paw_px,
                  far_seen(tr.run, n, paws, pred3) if tr.params.far_seen else None)
    return cands[cams[0], paws[0]].n == 0


def test_a_candidate_on_a_far_paw_seen_in_its_pair_is_dropped_whatever_the_window():
    assert _dropped(2)                 # before: kept (nearer the window centre than the far paw's projection)
    assert not _dropped(1)             # a far paw seen in one camera only: the centre test as before
