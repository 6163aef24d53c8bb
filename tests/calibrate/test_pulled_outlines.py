"""Issue 15 point 1, pulled outlines: a ball whose dim side merges with a column or a background of
its own colour.

On those rays the rim has no contrast and the strongest change is the column's edge beyond it, 2-7
px out on a 45 px ball: an arc of ~100 degrees that the robust circle fit's own cut-off (a few MADs
of a scatter the arc itself widens) kept, so the outline grew ~6% and its centre moved 2-2.5 px
toward the column; leave-one-out then rejected the ball. Tuning scene 3 of
labrig.sim.lego_scenes.random_scene resized to 40 and 45 px as benchmarks/calibrate_objects.py
resizes them; each ball looked for (finding._look) about its true centre with the finder's search."""
import dataclasses

import numpy as np

from labrig.calibrate import finding
from labrig.calibrate.ball_finder import as_float_rgb, find_ball
from labrig.sim.lego_scenes import random_scene


def _camera(seed: int, c: int, px: float):
    sc = random_scene(seed)
    px_per_mm = float(np.median(sc.truth(0)["diameter_px"])) / sc.ball_diameter
    sc = dataclasses.replace(sc, ball_diameter=px / px_per_mm)
    return as_float_rgb(sc.render(c)), sc.truth(c)


def test_an_outline_pulled_by_a_dark_column_is_the_ball():
    """Scene 3 at 45 px, camera 0, marker 22: a navy ball in front of a navy blotch (the same colour
    over ~100 degrees of its rim); scene 3 at 40 px, camera 2, marker 16: a blue ball whose shaded
    bottom sits on a black stud. Both were found 2-2.5 px off at 1.06x and 1.0x the radius."""
    for px, cam, m in ((45.0, 0, 22), (40.0, 2, 16)):
        img, t = _camera(3, cam, px)
        r = 0.5 * t["diameter_px"][m]
        for start in (t["uv"][m], t["uv"][m] + [0.6, -0.5]):
            b = finding._look(img, start, r, finding.search_px(r, 2 * r))
            assert b.status == "ok" and finding._size_ok(b.radius, r), (m, b)
            assert np.linalg.norm(b.centre - t["uv"][m]) < 0.6, (m, b.centre - t["uv"][m])


def test_a_ball_behind_a_column_is_still_occluded():
    """A ball half behind a column in front (edges inside its circle on one side) stays "occluded":
    the merged-rim rule is for rims whose edge is farther out than the circle, or none."""
    from tests.calibrate.synth import render_balls

    uv = np.array([[60.0, 60.0]])
    img = render_balls(uv, np.array([15.0]), size=(120, 120), rng=np.random.default_rng(0))
    img = as_float_rgb(img)
    img[:, 70:] = img[5, 5]                    # a column of the background's colour in front: ~96 degrees hidden
    b = find_ball(img, uv[0], 15.0, 3.0, radius_sd=0.12)
    assert b.status != "ok", b
