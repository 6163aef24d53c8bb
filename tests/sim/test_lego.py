"""The Lego calibration object: shipped file, geometry, visibility, rendering."""
from __future__ import annotations

import numpy as np

from labrig.geometry.dlt import project
from labrig.sim import lego
from labrig.sim.rig import SimRig


def test_shipped_object_file_is_the_model(tmp_path):
    assert lego.DATA_FILE.read_text().splitlines()[0] == "x,y,z"
    pts = lego.read_object_csv(lego.DATA_FILE)
    assert pts.shape == (25, 3)
    np.testing.assert_allclose(pts, lego.marker_points(), atol=1e-3)
    lego.write_object_csv(tmp_path / "o.csv")
    np.testing.assert_allclose(lego.read_object_csv(tmp_path / "o.csv"), pts)


def test_markers_follow_lego_geometry_and_are_not_coplanar():
    pts = lego.marker_points()
    # x, y on the 8 mm stud grid; heights = plate + whole bricks + a constant ball offset.
    assert np.allclose(np.mod(pts[:, 0] - pts[0, 0], lego.STUD), 0)
    assert np.allclose(np.mod(pts[:, 1] - pts[0, 1], lego.STUD), 0)
    bricks = (pts[:, 2] - pts[:, 2].min()) / lego.BRICK
    assert np.allclose(bricks, np.rint(bricks))
    assert len(set(np.rint(bricks))) >= 4 and len(set(pts[:, 1])) >= 5
    s = np.linalg.svd(pts - pts.mean(0), compute_uv=False)
    assert s[-1] / s[0] > 0.1                                # far from any plane


def test_dlt_from_the_markers_is_well_conditioned(rig):
    for c, cam in enumerate(rig.cameras):
        X, uv = rig.lego_points, rig.marker_uv[c]
        rows = []
        for (x, y, z), (u, v) in zip(X, uv):
            rows.append([x, y, z, 1, 0, 0, 0, 0, -u * x, -u * y, -u * z])
            rows.append([0, 0, 0, 0, x, y, z, 1, -v * x, -v * y, -v * z])
        A = np.array(rows)
        # Normalised condition: scale columns to unit norm first.
        A = A / np.linalg.norm(A, axis=0)
        assert np.linalg.cond(A) < 1e4
        L = np.linalg.lstsq(np.array(rows), uv.reshape(-1), rcond=None)[0]
        np.testing.assert_allclose(project(L, X), uv, atol=1e-4)
        np.testing.assert_allclose(L, cam.dlt, rtol=1e-5, atol=1e-8)


def test_every_marker_is_visible_to_every_camera(rig):
    assert rig.marker_visible.shape == (4, 25) and rig.marker_visible.all()
    for cam in rig.cameras:
        assert rig._lego.fully_visible(cam).all()
    np.testing.assert_allclose(rig.marker_uv, np.stack([project(c.dlt, rig.lego_points) for c in rig.cameras]))


def test_calibration_image_shows_the_balls_at_their_true_pixels(quiet_rig):
    for c in range(4):
        rgb = quiet_rig.render_calibration_rgb(c)
        for u, v in np.rint(quiet_rig.marker_uv[c]).astype(int):
            r, g, b = rgb[v, u].astype(int)
            assert r > 200 and g > 200 and b > 130, (c, u, v, rgb[v, u])
        raw = quiet_rig.render_calibration(c)
        assert raw.shape == (700, 2048) and raw.dtype == np.uint8


def test_distorted_calibration_marker_truth_follows_the_image():
    d = SimRig(seed=0, n_frames=10, distortion=True, noise=0.0)
    rgb = d.render_calibration_rgb(0)
    ok = 0
    for u, v in np.rint(d.marker_uv[0]).astype(int):
        r, g, b = rgb[v, u].astype(int)
        ok += r > 200 and g > 200 and b > 130
    assert ok >= 24
    assert np.abs(d.marker_uv[0] - project(d.cameras[0].dlt, d.lego_points)).max() > 0.5
