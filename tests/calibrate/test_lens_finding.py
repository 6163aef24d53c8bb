"""Issue 15 points 1 and 5: the marker finder through a distorting lens keeps the markers at the edges.

The plain DLT cannot put the outermost markers of a distorting lens where they are (tuning scenes
1 and 3 with the simulator's distortion, 50 px balls: up to 1.2 px with their true centres), and
the finder dropped them: plain leave-one-out flagged them, and a seed there was dropped by the
final seed check (0.75 px). labrig.calibrate.lenscam gives both checks the DLT + k1 camera."""
import numpy as np

from labrig.calibrate import finding, outliers
from labrig.calibrate.ball_finder import as_float_rgb
from labrig.calibrate.marker_state import Markers
from labrig.geometry.fit import leave_one_out
from labrig.sim.lego_scenes import random_scene


def _true(sc, c, sd=0.05):
    t = sc.truth(c)
    uv = np.where(t["full"][:, None], t["uv"], np.nan)
    return t, uv + np.random.default_rng(c).normal(0, sd, uv.shape)


def test_leave_one_out_keeps_the_edge_markers_of_a_distorting_lens():
    for seed, c in ((1, 0), (1, 3), (3, 2)):
        sc = random_scene(seed, distortion=True)
        t, uv = _true(sc, c)
        assert np.flatnonzero(leave_one_out(sc.object_points, uv)["flagged"]).size   # the case
        status = ["found"] * 25
        outliers.reject_unsupported(sc.object_points, uv, status)
        assert status.count("rejected by leave-one-out") == 0, (seed, c)
    moved = uv.copy()
    m = int(np.flatnonzero(t["full"])[10])
    moved[m] += [2.0, 1.0]                                   # a ball found 2.2 px off is still rejected
    outliers.reject_unsupported(sc.object_points, moved, status)
    assert status[m] == "rejected by leave-one-out"


def test_a_seed_at_the_edge_of_a_distorting_lens_is_kept():
    """Tuning scene 1 with distortion, cam 3: seed 23 (the outermost marker) snapped within 0.1 px
    of its centre; the plain DLT of the other markers put it more than 0.75 px away and it was
    dropped ("no ball found")."""
    sc = random_scene(1, distortion=True)
    t, uv = _true(sc, 3)
    obj = sc.object_points
    ids = [23, 1, 5, 9, 14, 18]
    assert all(t["full"][ids])
    status = ["found" if t["full"][m] else "occluded" for m in range(25)]
    for m in ids:
        status[m] = "marked+snapped"
    mk = Markers(uv, 0.5 * t["diameter_px"] * t["full"], status, np.zeros(25, bool), np.zeros(25, bool))
    finding._check_snapped(as_float_rgb(sc.render(3)), obj, mk,
                           np.full(25, sc.ball_diameter), (sc.width, sc.height), ("marked+snapped",))
    assert status[23] == "marked+snapped" and np.linalg.norm(uv[23] - t["uv"][23]) < 0.3
