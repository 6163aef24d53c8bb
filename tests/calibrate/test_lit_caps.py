"""Issue 15 point 1, lit caps: a ball lit from one side in dim light on a dark column.

Its lit part shows a round outline smaller than the ball and off its centre toward the light
(the "lit cap"); the dim rest of the ball is barely above the column. Tuning scene 1735
(labrig.sim.lego_scenes.random_scene, white balls on black columns, ambient 0.19), resized to
7 px as benchmarks/calibrate_objects.py does, and at its own size (12 px)."""
import dataclasses

import numpy as np

from labrig.calibrate import finding
from labrig.calibrate.ball_finder import as_float_rgb, find_ball
from labrig.sim.lego_scenes import random_scene


def _scene(px: float | None):
    sc = random_scene(1735)
    if px is None:
        return sc
    px_per_mm = float(np.median(sc.truth(0)["diameter_px"])) / sc.ball_diameter
    return dataclasses.replace(sc, ball_diameter=px / px_per_mm)


def test_a_lit_cap_is_refitted_to_the_whole_ball():
    """Scene 1735 at 7 px, camera 1: the outline fit takes the lit cap (0.7-0.86 of the radius,
    1-2 px toward the light); the lit-ball model fitted where the outline is too small puts the
    centre within 0.5 px of the ball's on nearly every such ball."""
    sc = _scene(7.0)
    img, t = as_float_rgb(sc.render(1)), sc.truth(1)
    rng = np.random.default_rng(0)
    free, looked = [], []
    for m in np.flatnonzero(t["full"])[:14]:
        r = 0.5 * t["diameter_px"][m]
        g = t["uv"][m] + rng.normal(0, 0.7, 2)
        b = find_ball(img, g, r, 3.0, radius_sd=0.12)
        if not (b.status == "ok" and b.radius < 0.88 * r):
            continue                                         # not a cap
        free.append(np.linalg.norm(b.centre - t["uv"][m]))
        lb = finding._look(img, g, r, 3.0)
        looked.append(np.linalg.norm(lb.centre - t["uv"][m]) if lb.status == "ok" else np.inf)
    assert len(free) >= 6 and np.median(free) > 1.0          # the case: caps, > 1 px off
    assert np.mean(np.array(looked) <= 0.5) >= 0.6, np.round(looked, 2)


def test_the_seeds_size_is_the_ball_not_its_lit_cap():
    """Scene 1735 at 12 px, camera 0, the benchmark's seed draw: three seeds show the ball and
    its cap, one only the cap, two neither. Counting every outline offered, the caps won (0.63 of
    the diameter: then every ball was found at its cap, 25 markers 2-4 px off); each seed voting
    for its largest round outline gives the ball (within 5%)."""
    sc = _scene(None)
    img, t, obj = sc.render(0), sc.truth(0), sc.object_points
    rng = np.random.default_rng(1735 * 10)
    seeds = np.full((25, 2), np.nan)
    ids = rng.choice(np.flatnonzero(t["full"]), 6, replace=False)
    seeds[ids] = t["uv"][ids] + rng.normal(0, 1.5, (6, 2))
    L0 = finding._camera(obj, seeds, (img.shape[1], img.shape[0]))
    d = finding.seed_diameter(as_float_rgb(img), seeds, finding.px_per_mm(L0, obj))
    assert abs(d / sc.ball_diameter - 1.0) < 0.05, d / sc.ball_diameter
