"""Calibration on the simulated rig (labrig.sim): the issue's done-when figures.

These use the rig's own calibration images (Bayer RGGB, 2048 x 700), its
exact marker projections and its object file.
"""
import numpy as np
import pytest

from labrig.geometry.dlt import project, reconstruct
from labrig.geometry.fit import fit_dlt, leave_one_out, marker_errors, rms_residual
from labrig.calibrate.io import read_dlt_csv, read_object_csv, write_dlt_csv
from labrig.calibrate.rig import calibrate_images

from labrig.sim.rig import SimRig


@pytest.fixture(scope="module")
def rig():
    return SimRig(seed=0)


@pytest.fixture(scope="module")
def images(rig):
    return {name: rig.render_calibration(c) for c, name in enumerate(rig.camera_names)}


def _visible_uv(rig):
    uv = np.asarray(rig.marker_uv, float).copy()
    uv[~np.asarray(rig.marker_visible)] = np.nan
    return uv


def test_shipped_object_file_is_the_rig_object(rig):
    from pathlib import Path
    import labrig
    path = Path(labrig.__file__).parent / "data" / "lego_object.csv"
    np.testing.assert_allclose(read_object_csv(path), rig.lego_points, atol=1e-3)


def test_noise_free_markers_reproject_within_a_hundredth_pixel(rig):
    uv = _visible_uv(rig)
    for c in range(len(rig.cameras)):
        L = fit_dlt(rig.lego_points, uv[c])
        assert np.nanmax(np.abs(marker_errors(L, rig.lego_points, uv[c]))) < 0.01
        assert np.nanmax(np.abs(project(L, rig.lego_points) - project(rig.cameras[c].dlt, rig.lego_points))) < 0.01


def test_half_pixel_noise_residual_and_3d_error(rig):
    rng = np.random.default_rng(11)
    obj = rig.lego_points
    sig, e3 = [], []
    for _ in range(8):
        noisy = _visible_uv(rig) + rng.normal(0.0, 0.5, (len(rig.cameras), len(obj), 2))
        fits = np.array([fit_dlt(obj, u) for u in noisy])
        sig += [rms_residual(marker_errors(f, obj, u), 11) for f, u in zip(fits, noisy)]
        xyz = reconstruct(fits, np.swapaxes(noisy, 0, 1))[0]
        e3.append(np.sqrt(np.nanmean(np.sum((xyz - obj) ** 2, axis=1))))
    assert 0.42 < np.mean(sig) < 0.58
    assert np.mean(e3) < 0.5                          # mm: markers from all cameras


def test_detection_and_six_marks_find_every_visible_marker(rig, images):
    rng = np.random.default_rng(12)
    vis = np.asarray(rig.marker_visible)
    seeds = np.full((len(images), 25, 2), np.nan)
    for c in range(len(images)):
        idx = rng.choice(np.flatnonzero(vis[c]), 6, replace=False)
        seeds[c, idx] = rig.marker_uv[c, idx] + rng.normal(0.0, 2.0, (6, 2))   # sloppy clicks
    cal, fits, _ = calibrate_images(images, rig.lego_points, seeds, bayer="RGGB")
    for c, f in enumerate(fits):
        found = np.all(np.isfinite(f.uv), axis=1)
        assert np.array_equal(found, vis[c]), f.name
        err = np.linalg.norm(f.uv[found] - rig.marker_uv[c][found], axis=1)
        assert err.max() < 0.7 and np.median(err) < 0.25, f.name
        assert f.rms < 0.3 and not f.flagged, f.name
    xyz = reconstruct(cal.coefs, np.swapaxes(np.array([f.uv for f in fits]), 0, 1))[0]
    assert np.nanmax(np.linalg.norm(xyz - rig.lego_points, axis=1)) < 0.3          # mm


def test_leave_one_out_flags_a_marker_moved_by_5px(rig):
    rng = np.random.default_rng(13)
    for c in range(len(rig.cameras)):
        uv = _visible_uv(rig)[c] + rng.normal(0.0, 0.5, (25, 2))
        m = int(rng.choice(np.flatnonzero(np.isfinite(uv[:, 0]))))
        uv[m] += 5.0 * np.array([np.cos(c), np.sin(c)])
        assert list(np.flatnonzero(leave_one_out(rig.lego_points, uv)["flagged"])) == [m]


@pytest.mark.parametrize("origin", ["upper-left", "lower-left"])
def test_origin_round_trip_reconstructs_identically(rig, tmp_path, origin):
    L = np.array([c.dlt for c in rig.cameras])
    H = rig.calibration.image_size[1]
    write_dlt_csv(tmp_path / "c.csv", L, origin, H)
    back = read_dlt_csv(tmp_path / "c.csv", origin, H)
    uv = np.swapaxes(_visible_uv(rig), 0, 1)
    np.testing.assert_allclose(reconstruct(back, uv)[0], reconstruct(L, uv)[0], atol=1e-9)
    np.testing.assert_allclose(reconstruct(back, uv)[0], rig.lego_points, atol=1e-6)


def test_calibrate_images_reuses_markers_found_already(rig, images, monkeypatch):
    """The TUI's fit passes the markers its snaps found (calibrate_images(found=...)): not searched again."""
    from labrig.calibrate import rig as calibrate_rig
    uv = _visible_uv(rig)
    found = {n: (uv[c], ["found" if np.isfinite(uv[c, m, 0]) else "not found" for m in range(25)])
             for c, n in enumerate(images)}

    def no_search(*a, **k):
        raise AssertionError("searched again")
    monkeypatch.setattr(calibrate_rig, "find_markers", no_search)
    seeds = np.where(np.isfinite(uv), uv, np.nan)
    cal, fits, _ = calibrate_images(images, rig.lego_points, seeds, bayer="RGGB", found=found, distortion=False)
    for c, f in enumerate(fits):
        np.testing.assert_array_equal(f.uv, uv[c])
        assert f.rms < 0.01
