"""A hidden paw's prediction is not evidence (no identity swap on it); the side's order guides a search.

The demo's held-out trial lost a hind paw behind the body during a fast swing; its coasting prediction
flew forward past the front paw, and the swap check then handed the front paw's blob to the hidden hind
paw (and the drifting prediction to the front paw). Here: the synthetic rig's right hind paw is hidden
in both cameras for a few frames, its filter pushed 45 mm ahead of the front paw.
"""
from __future__ import annotations

import numpy as np

from labrig.store.tracks import STATUS
from labrig.track.pipeline import TrackingSession
from labrig.track.source import CallableSource

from .synth import SynthRig

FRONT, HIND = 0, 1          # front_right, hind_right (cameras 0 and 1)
HIDDEN = range(1, 9)


def _session(params):
    rig = SynthRig(n_frames=12)

    def frame(c, f):
        img = rig.render_rgb(c, f)
        if c in (0, 1) and f in HIDDEN:                  # the hind paw behind something: belt colour over it
            u, v = rig.uv[f, c, HIND]
            img[max(0, int(v) - 14):int(v) + 3, max(0, int(u) - 10):int(u) + 11] = rig.belt
        return img
    src = CallableSource(frame, rig.n_frames, rig.calibration, camera_sides=rig.sides)
    ses = TrackingSession(src, rig.init_csv(), method="full", params=params)
    tr = ses._tr
    tr.filter3d[HIND].x[0] = tr.filter3d[FRONT].x[0] + 45.0   # a drifted prediction, ahead of the front paw
    tr.filter3d[HIND].x[3:] = 0.0
    tr.coasting[HIND] = 1
    for _ in HIDDEN:
        ses.step()
    return ses.run, rig


def test_a_coasting_paw_ahead_of_its_mate_does_not_swap_their_identities():
    off = {"coast_band_mm": None}            # the prediction is not held near the others: it stays ahead
    run, rig = _session(off)
    assert not any(e["kind"] == "swap" for e in run.events), run.events
    for f in HIDDEN:
        for c in (0, 1):
            assert run.status[f, c, FRONT] == STATUS["detected"]
            assert np.hypot(*(run.xy[f, c, FRONT] - rig.uv[f, c, FRONT])) < 4.0, (f, c)
    assert np.nanmax(run.xyz[list(HIDDEN), HIND, 0] - run.xyz[list(HIDDEN), FRONT, 0]) > 30.0


def test_a_lost_front_paw_is_searched_for_ahead_of_its_seen_hind_paw():
    """Its own prediction has drifted far behind the animal: the recovery window goes where the side's
    order puts a front paw (ahead of its hind paw), not to the drifted prediction clipped near the others."""
    def lost_then(params):
        rig = SynthRig(n_frames=20, offsets=(0.0, 0.0, 0.5, 0.5))   # the right paws in step, 50 mm apart
        ses = TrackingSession(rig, rig.init_csv(), method="slic3d", params=params)
        tr = ses._tr
        tr.filter3d[FRONT].x[0] = tr.filter3d[HIND].x[0] - 90.0
        tr.filter3d[FRONT].x[3:] = 0.0
        tr.coasting[FRONT] = tr.params.max_coast + 1
        for _ in range(6):
            ses.step()
        return ses.run, rig, ses.next_frame - 1
    run, rig, n = lost_then({})
    assert any(e["kind"] == "recovered" and e["paws"] == ["front_right"] for e in run.events)
    for c in (0, 1):
        assert np.hypot(*(run.xy[n, c, FRONT] - rig.uv[n, c, FRONT])) < 4.0
    off, rig, n = lost_then({"recover_ahead_mm": None})
    assert not any(e["kind"] == "recovered" and e["paws"] == ["front_right"] for e in off.events)
