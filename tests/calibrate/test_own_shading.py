"""The shading bias taken off found centres: the camera's, or a ball's own where its background makes it.

labrig.calibrate.shading_bias.take_off_shading: a ball whose outline was found all round and whose
shading model fits it gets its own model's offset; every other ball the median of the camera's."""
import numpy as np

from labrig.calibrate import shading_bias
from labrig.calibrate.ball_finder import Ball
from labrig.calibrate.marker_state import Markers
from labrig.calibrate.shading import ShadedFit


def _ball(all_round: bool) -> Ball:
    return Ball(np.zeros(2), 10.0, "ok", 1.0 if all_round else 0.8, 7.5 if all_round else 40.0, 30.0)


def test_all_round_balls_whose_model_fits_get_their_own_offset(monkeypatch):
    """Ball 0: all round, its model fits: its own offset (0.8, -0.2). Ball 1: a part of its rim hidden
    or merged: the camera's (0.05, 0), whatever its model says. Ball 2: all round but the model does
    not explain it (misfit 0.8 of its contrast): the camera's. Ball 3: its own offset within 0.15 px
    of the camera's (the models' scatter): the camera's."""
    n = 9
    own = {0: (np.array([0.8, -0.2]), 2.0), 1: (np.array([0.9, 0.4]), 2.0), 2: (np.array([-0.7, 0.5]), 40.0),
           3: (np.array([0.15, 0.05]), 2.0)}

    def fake(img, c, r):
        m = int(round(c[0]))
        off, rms = own.get(m, (np.array([0.05, 0.0]), 2.0))
        return ShadedFit(off, r, 0.8, np.array([0.0, 0.0, -1.0]), rms, True, 50.0)

    monkeypatch.setattr(shading_bias, "shading_offset", fake)
    mk = Markers.unknown(n)
    for m in range(n):
        b = _ball(all_round=m != 1)
        b.centre = np.array([float(m), 100.0])
        mk.set_found(m, b, "found")
    assert mk.all_round.tolist() == [m != 1 for m in range(n)]
    shading_bias.take_off_shading(np.zeros((4, 4, 3), np.float32), mk, mk.balls())
    shift = np.c_[np.arange(n), np.full(n, 100.0)] - mk.uv
    np.testing.assert_allclose(shift[0], [0.8, -0.2])
    np.testing.assert_allclose(shift[1:], np.tile([0.05, 0.0], (n - 1, 1)))


def test_a_dropped_or_clicked_marker_is_not_all_round():
    mk = Markers.unknown(3)
    for m in range(3):
        mk.set_found(m, _ball(True), "found")
    mk.drop(0, "no ball found")
    mk.set_clicked(1, np.array([5.0, 5.0]))
    mk.uv[2] = np.nan                                   # leave-one-out's rejection sets uv only
    mk.settle()
    assert not mk.all_round.any()


def test_backlit_balls_in_front_of_their_own_colour_keep_no_bias():
    """Tuning scene 3 (labrig.sim.lego_scenes.random_scene; blue balls lit from behind, 23-30 px),
    camera 0, 6 seeds clicked 1.5 px off as benchmarks/calibrate_objects.py draws them. Each ball shows
    a thin lit crescent on one rim; in front of the blue background its outer edge is faint and the
    outline takes its inner edge, 0.5-1 px toward the dark side, in front of the black column there is
    no bias: the camera's median offset (0.04 px) left 9 whole balls 0.5-1 px off and the true markers'
    reprojection at 0.38 px. With each all-round ball's own offset: 4 and 0.25 px."""
    from labrig.calibrate.finding import find_markers_scaled
    from labrig.geometry.dlt import project
    from labrig.geometry.fit import fit_dlt
    from labrig.sim.lego_scenes import random_scene

    sc = random_scene(3)
    t = sc.truth(0)
    rng = np.random.default_rng(3)
    seeds = np.full((25, 2), np.nan)
    ids = rng.choice(np.flatnonzero(t["full"]), 6, replace=False)
    seeds[ids] = t["uv"][ids] + rng.normal(0, 1.5, (6, 2))
    uv, _, _ = find_markers_scaled(sc.render(0), sc.object_points, seeds)
    used = np.all(np.isfinite(uv), axis=1)
    full = t["full"]
    err = np.linalg.norm(uv - t["uv"], axis=1)
    assert used[full].mean() >= 0.95
    assert (err[used & full] > 0.4).sum() <= 6, np.round(err[used & full], 2)
    true_rms = np.sqrt(np.mean(np.sum((project(fit_dlt(sc.object_points, uv, refine=True), sc.object_points[full])
                                       - t["uv"][full]) ** 2, axis=1)))
    assert true_rms < 0.32, true_rms
