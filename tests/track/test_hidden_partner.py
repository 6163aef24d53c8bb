"""A paw hidden in both cameras before it has a stride history follows the paw that swings with it.

Found on the tuning family white-grey-fast (seed 1): the front right paw lifts off at frame 0, hides in both
its cameras at frame 2 and swings ~40 mm forward; its damped filter stayed near the lift-off, the paw came
into view ~100 px ahead of its window at frame 7, and its track was lost at every stride after
(labrig.track.partner). At a trot the diagonal paw (hind left) swings with it.
"""
import numpy as np

from labrig.track.partner import partner_point, swing_partner


def _xyz(vel: dict[int, list[float]], z1: dict[int, float] | None = None) -> np.ndarray:
    xyz = np.zeros((2, 4, 3))
    for q, v in vel.items():
        xyz[1, q] = v
    for q, z in (z1 or {}).items():
        xyz[1, q, 2] = z
    return xyz


def test_the_partner_is_the_other_paw_in_swing_nearest_in_velocity():
    stance = [-2.0, 0.0, 0.0]
    xyz = _xyz({0: [0.5, 1.0, 1.3], 1: stance, 2: stance, 3: [0.5, -0.4, 0.6]})
    assert swing_partner(xyz, 0, 1, [1, 2, 3], 1.0) == 3
    assert swing_partner(xyz, 0, 1, [1, 2], 1.0) is None            # the swinging paw is not tracked now
    walk = _xyz({0: [0.5, 1.0, 1.3], 1: stance, 2: stance, 3: [-1.9, 0.0, 0.0]})
    assert swing_partner(walk, 0, 1, [1, 2, 3], 1.0) is None        # a walk: no other paw swings with it
    pace = _xyz({0: [0.5, 1.0, 1.3], 1: [0.5, -0.4, 0.6], 2: stance, 3: stance})
    assert swing_partner(pace, 0, 1, [1, 2, 3], 1.0) is None        # its own side's mate: never
    landing = _xyz({0: [0.1, -1.1, 1.4], 1: stance, 2: stance, 3: [1.5, -0.2, -0.7]}, {3: 3.0})
    assert swing_partner(landing, 0, 1, [1, 2, 3], 1.0) is None     # a gallop: the hind paw lands as it rises
    falling = _xyz({0: [2.0, 2.5, 0.4], 1: stance, 2: stance, 3: [1.8, -0.6, -0.6]}, {3: 3.0})
    assert swing_partner(falling, 0, 1, [1, 2, 3], 1.1) is None     # near in velocity, but it lands as it rises
    hid_in_stance = _xyz({0: stance, 1: stance, 2: [0.5, 0.0, 1.0], 3: [0.5, 0.0, 1.0]})
    assert swing_partner(hid_in_stance, 0, 1, [1, 2, 3], 1.0) is None
    assert np.allclose(partner_point(xyz, 0, 1, 3, xyz[1, 3] + [20.0, 5.0, 30.0], (0.0, 13.0)),
                       xyz[1, 0] + [20.0, 0.0, 13.0 - 1.3])         # along the belt and up (capped), not across


def test_the_first_hidden_swing_of_a_trot_follows_the_diagonal_paw():
    from labrig.track.params import TrackParams

    from .hidden import hidden_swing
    h = hidden_swing("white-grey-fast", 1, 16, 0, 2, with_3d=True)     # a tuning family; front right from frame 2
    truth, paw, hide, cams, run = h.truth, h.paw, h.hide, h.cams, h.run

    def worst(params):
        guide, kf, lateral = h.predictors(params)
        err = []
        for k in range(1, 11):                # frames 3..12 of the swing (at frame 2 it was not missed yet)
            n = hide + k
            run.xyz[n - 1, [1, 2, 3]] = truth.xyz[n - 1, [1, 2, 3]]    # the other paws tracked
            centre = {(c, paw): truth.uv[hide - 1, c, paw] for c in cams}
            pred3 = {paw: kf.position, **{q: truth.xyz[n, q] for q in (1, 2, 3)}}
            guide.hidden(run, n, cams, paw, k, kf, lateral, pred3, centre, {0: k, 1: 0, 2: 0, 3: 0})
            err += [float(np.hypot(*(centre[c, paw] - truth.uv[n, c, paw]))) for c in cams]
        return max(err)
    assert worst(TrackParams()) < 15.0                                 # within a wrong frame's 15 px (11 px)
    assert worst(TrackParams(hidden_partner_mm=None)) > 50.0            # the paw stays at its lift-off


def test_white_grey_fast_seed_1s_front_right_paw_is_found_again_after_its_first_hidden_swing():
    from labrig.sim.rig import SimRig
    from labrig.track.pipeline import TrackingSession
    from labrig.track.source import as_source

    from labrig.conventions import PAWS
    rig = SimRig(seed=1, n_frames=14, family="white-grey-fast")         # a tuning family
    rows = ["camera,paw,frame,x,y"] + [f"{c + 1},{paw},0,{rig.truth.uv[0, c, p, 0]:.2f},{rig.truth.uv[0, c, p, 1]:.2f}"
                                       for c in range(4) for p, paw in enumerate(PAWS) if paw.endswith(rig.sides[c])]
    ses = TrackingSession(as_source(rig), "\n".join(rows) + "\n", method="full")         # exact clicks at frame 0
    for _ in range(ses.next_frame, 14):
        ses.step({})
    cams = [c for c in range(4) if rig.sides[c] == "right"]
    err = np.hypot(*(ses.run.xy[7:14, cams, 0] - rig.truth.uv[7:14, cams, 0]).transpose(2, 0, 1))
    assert np.nanmax(err) < 5.0                   # seen again from frame 7 (the old filter: 90-190 px off)
