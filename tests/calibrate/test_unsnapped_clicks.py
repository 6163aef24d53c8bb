"""Issue 15, small balls: a seed kept at its click (not snapped to a ball) does not steer the search.

A click 3-5 px off that snapped to no ball stays where it was clicked; kept in the seeds' pinhole
camera, it bent the predictions at the far end of the object, where the search took neighbouring
balls one batch after the other. A search the DLT fits badly is searched again with such clicks left
out of the camera once balls carry it (finding.RETRY_RMS_PX, finding.CLICKS_OUT_FROM). Tuning scenes
(labrig.sim.lego_scenes.random_scene, seeds < 2000) resized as benchmarks/calibrate_objects.py does;
the seeds are drawn as the tuning evaluation draws them (numpy rng [scene, size]: per camera 6 whole
balls, clicked 1.5 px off)."""
import numpy as np
import pytest

from labrig.calibrate import finding
from labrig.calibrate.ball_finder import Ball

from .scenes import resized, search_camera


@pytest.mark.parametrize("seed, px, cam, why", [
    (9, 6, 1, "a click 3.6 px off, not snapped: 15 markers found 5-44 px off"),
    (1, 7, 3, "clicks 3.3 and 1.6 px off, not snapped: 7 markers found 4-8 px off")])
def test_an_unsnapped_click_does_not_bend_the_search(seed, px, cam, why):
    """The camera finds >= 95% of its whole balls and none more than 1.5 px off."""
    share, off = search_camera(resized(seed, px), cam, [seed, px])
    assert share >= 0.95, (why, share)
    assert not len(off), (why, np.round(off, 1))


def test_the_camera_leaves_clicks_out_once_enough_balls_are_found():
    """finding._fit_uv in the second search: below CLICKS_OUT_FROM balls every known marker, from it
    on the balls only; in the first search every known marker."""
    def ball(m):
        return Ball(np.array([10.0 * m, 5.0]), 3.0, "ok", 1.0, 0.0, 10.0)

    n = finding.CLICKS_OUT_FROM
    mk = finding.Markers.unknown(n + 2)
    for m in range(n - 1):
        mk.set_found(m, ball(m), "marked+snapped")
    mk.set_clicked(n + 1, np.array([70.0, 5.0]))
    assert np.isfinite(finding._fit_uv(mk, True)[n + 1]).all()
    mk.set_found(n - 1, ball(n - 1), "found")
    assert np.isfinite(finding._fit_uv(mk, False)[n + 1]).all()
    fit = finding._fit_uv(mk, True)
    assert np.isnan(fit[n + 1]).all() and np.isfinite(fit[:n]).all() and np.isfinite(mk.uv[n + 1]).all()
