"""Ball detection, debayering and naming markers from 6 marked ones."""
import numpy as np
import pytest

from labrig.calibrate._debayer import debayer
from labrig.geometry.dlt import dlt_from_camera_matrix, project
from labrig.calibrate.markers import detect_balls, match_markers
from labrig.errors import CalibrationError
from tests.calibrate.synth import H, W, lego_object, mosaic_rggb, render_balls, rig_matrices

X = lego_object()
L = np.array([dlt_from_camera_matrix(P) for P in rig_matrices()])
UV = np.swapaxes(project(L, X), 0, 1)


def test_rggb_debayer_keeps_colours():
    rgb = np.zeros((8, 8, 3), np.uint8)
    rgb[..., 0] = 200
    out = debayer(mosaic_rggb(rgb), "RGGB")
    assert out[2:-2, 2:-2, 0].min() == 200 and out[2:-2, 2:-2, 1:].max() == 0
    with pytest.raises(CalibrationError, match="unknown Bayer pattern"):
        debayer(mosaic_rggb(rgb), "RGBG")


@pytest.fixture(scope="module")
def image0():
    uv = UV[0].copy()
    uv[[5, 18]] = np.nan                                  # hidden in this camera
    rng = np.random.default_rng(0)
    return debayer(mosaic_rggb(render_balls(uv, rng=rng)), "RGGB"), uv


def test_detection_is_subpixel_and_ignores_coloured_bricks(image0):
    img, uv = image0
    d = detect_balls(img)
    vis = uv[np.isfinite(uv[:, 0])]
    assert len(d.centers) == len(vis)                      # the red brick is not a ball
    dist = np.linalg.norm(d.centers[:, None] - vis[None], axis=-1).min(axis=1)
    assert dist.max() < 0.15
    assert np.all((d.radii > 3) & (d.radii < 7))


def test_six_marked_markers_name_all_visible(image0):
    img, uv = image0
    rng = np.random.default_rng(1)
    seeds = np.full((25, 2), np.nan)
    idx = [0, 3, 11, 14, 22, 24]
    seeds[idx] = uv[idx] + rng.normal(0.0, 2.0, (6, 2))    # sloppy clicks
    found, status = match_markers(X, seeds, detect_balls(img), (W, H))
    vis = np.isfinite(uv[:, 0])
    assert np.array_equal(np.isfinite(found[:, 0]), vis)
    assert np.nanmax(np.linalg.norm(found - uv, axis=1)) < 0.15
    assert status[5] == "not found" and status[0] == "marked+snapped" and status[1] == "found"


def test_marking_errors(image0):
    img, uv = image0
    seeds = np.full((25, 2), np.nan)
    seeds[:5] = uv[:5]
    with pytest.raises(CalibrationError, match="only 5 markers marked"):
        match_markers(X, seeds, detect_balls(img), (W, H))
    seeds[[6, 7]] = [[3000.0, 10.0], [20.0, 30.0]]
    with pytest.raises(CalibrationError, match="7 lie outside the 2048x700 image"):
        match_markers(X, seeds, detect_balls(img), (W, H))
    with pytest.raises(CalibrationError, match=r"must be \(25, 2\)"):
        match_markers(X, seeds[:20], detect_balls(img), (W, H))

