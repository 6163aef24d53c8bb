"""Issue 15 point 1 at the small end: 6-8 px balls from 6 seeds clicked 1.5 px off.

Tuning scenes (labrig.sim.lego_scenes.random_scene seeds < 2000) resized to 6 px balls as
benchmarks/calibrate_objects.py does, with the benchmark's own seed draws."""
import numpy as np
import pytest


from .scenes import benchmark_seeds, resized, search_camera


def test_the_seed_camera_is_not_a_local_minimum():
    """Scene 1 at 6 px, camera 2: the pinhole fit started from the linear DLT of the 6 clicks ends
    with the clicks 16-300 px off and every other marker 15-800 px wrong (24% found). Started also
    from SQPnP poses at several focal lengths it fits the clicks to their noise."""
    from labrig.calibrate.seedcam import pinhole_from_seeds
    from labrig.geometry.dlt import project
    from labrig.geometry.fit import fit_pinhole_dlt

    sc = resized(1, 6.0)
    t, seeds = benchmark_seeds(sc, 2, 1)
    obj, seen = sc.object_points, np.all(np.isfinite(seeds), axis=1)

    def off(L):
        return np.linalg.norm(project(L, obj) - t["uv"], axis=1)

    assert np.median(off(fit_pinhole_dlt(obj, seeds, (2048, 700)))[seen]) > 10     # the trap is there
    e = off(pinhole_from_seeds(obj, seeds, (2048, 700)))
    assert np.median(e[seen]) < 2.0 and np.median(e[t["full"]]) < 5.0, e


@pytest.mark.parametrize("seed, px, cam, why", [
    (1, 6.0, 2, "the seeds' pinhole fit fell in a local minimum"),
    (5, 6.0, 2, "a click 3.7 px off snapped to the neighbouring ball; far markers predicted 5-15 px off"),
    (8, 7.0, 1, "a click 4.7 px off did not snap and bent the camera at the far end until the end")])
def test_small_balls_are_found_from_poor_clicks(seed, px, cam, why):
    """The camera finds >= 95% of its whole 6-7 px balls, none more than 1.5 px off."""
    share, off = search_camera(resized(seed, px), cam, seed, shaded=False)
    assert share >= 0.95, (why, share)
    assert not len(off), (why, off)
