"""Point 5 of issue 15: reconstruction and projection everywhere through the calibration's lens model.

A simulated rig with lens distortion (the simulator's cameras with k1): the
tracker's coefficients (Tracker.coefs, where it obtains projection and
reconstruction from the calibration), the overlay and the DLTdv export must
use the lens model; reconstructing through it is far better than any plain DLT.
"""
import pickle

import numpy as np
import pytest

from labrig.calibrate.distortion import fit_distorted
from labrig.export.dltdv import write_dltdv
from labrig.export.overlay import paw_marks
from labrig.geometry.calibration import RigCalibration
from labrig.geometry.dlt import project, reconstruct
from labrig.geometry.fit import fit_dlt
from labrig.geometry.lens import LensDLT
from labrig.sim.lego_scenes import LegoScene
from labrig.store.tracks import STATUS, TrackingRun
from labrig.track import collisions as col
from labrig.track.params import TrackParams
from labrig.track.source import CallableSource
from labrig.track.tracker import Tracker

SC = LegoScene(distortion=True, zoom=1.0)
OBJ = SC.object_points
CAMS = SC.cameras()
NAMES = [c.name for c in CAMS]
GRID = np.stack(np.meshgrid(np.linspace(-90, 90, 7), np.linspace(-30, 30, 3), np.linspace(0, 40, 3)),
                -1).reshape(-1, 3)
SEEN = np.stack([c.project(GRID) for c in CAMS], axis=1)            # (N, C, 2): what the cameras see


def _calibrations():
    rng = np.random.default_rng(5)
    clicks = [c.project(OBJ) + rng.normal(0, 0.05, (len(OBJ), 2)) for c in CAMS]
    lens = [fit_distorted(OBJ, uv) for uv in clicks]
    with_lens = RigCalibration(coefs=np.array([L for L, _ in lens]), camera_names=NAMES, image_size=(2048, 700),
                               distortion=np.array([d for _, d in lens]))
    plain = RigCalibration(coefs=np.array([fit_dlt(OBJ, uv) for uv in clicks]), camera_names=NAMES,
                           image_size=(2048, 700))
    assert with_lens.distorted and not plain.distorted
    return with_lens, plain


WITH_LENS, PLAIN = _calibrations()


def _tracker_coefs(cal):
    src = CallableSource(lambda c, f: None, 2, cal, camera_sides=[c.side for c in CAMS])
    return Tracker(src, "full", TrackParams(), None).coefs


def _tracker_errors(cal):
    """3D error (mm) of the paw-volume points reconstructed by the tracker's side pairs,
    the one-camera ray error (mm) and its reprojection error (px)."""
    L = _tracker_coefs(cal)
    e3, ray, rep = [], [], []
    for pair in ([0, 1], [2, 3]):
        xyz = reconstruct(L[pair], SEEN[:, pair])[0]
        e3.append(np.linalg.norm(xyz - GRID, axis=1))
        xyz1 = np.array([col.xyz_from_views(L, pair, list(SEEN[k, pair]), None) for k in range(0, len(GRID), 5)])
        np.testing.assert_allclose(xyz1, xyz[::5], atol=1e-9)
        ray += [np.linalg.norm(col.ray_point(L[pair[0]], SEEN[k, pair[0]], GRID[k]) - GRID[k])
                for k in range(0, len(GRID), 5)]
        rep.append(np.linalg.norm(project(L[pair], GRID) - SEEN[:, pair], axis=-1).ravel())
    return np.sqrt(np.mean(np.concatenate(e3) ** 2)), float(np.max(ray)), np.sqrt(np.mean(np.concatenate(rep) ** 2))


def test_tracker_reconstructs_and_projects_through_the_lens_model():
    e_lens, ray_lens, rep_lens = _tracker_errors(WITH_LENS)
    e_plain, ray_plain, rep_plain = _tracker_errors(PLAIN)
    assert e_plain > 0.08 and rep_plain > 0.15               # the rig's lens matters on the paw volume
    assert e_lens < 0.25 * e_plain, (e_lens, e_plain)
    assert rep_lens < 0.35 * rep_plain, (rep_lens, rep_plain)
    assert ray_lens < 0.25 * ray_plain, (ray_lens, ray_plain)


def test_lens_coefficients_follow_the_cameras():
    L = WITH_LENS.lens_coefs
    assert isinstance(L[1], LensDLT) and L[1].shape == (11,)
    np.testing.assert_array_equal(L[1].distortion, WITH_LENS.distortion[1])
    np.testing.assert_array_equal(L[[3, 0]].distortion, WITH_LENS.distortion[[3, 0]])
    np.testing.assert_array_equal(L[2, :].distortion, WITH_LENS.distortion[2])
    assert type(L[1][8:11]) is np.ndarray and type(L * 2.0) is np.ndarray and type(L[:, 3]) is np.ndarray
    assert type(np.asarray(L, float)) is np.ndarray                          # np.asarray is the plain DLT part
    back = pickle.loads(pickle.dumps(L))
    np.testing.assert_array_equal(back.distortion, L.distortion)
    np.testing.assert_allclose(project(L, GRID), WITH_LENS.project(GRID))
    assert PLAIN.lens_coefs.distortion is None
    np.testing.assert_allclose(project(PLAIN.lens_coefs, GRID), project(PLAIN.coefs, GRID))


def _run():
    F = len(GRID)
    run = TrackingRun.empty(F, 4, method="full", camera_names=NAMES)
    run.xy[:] = SEEN[:, :, None, :]                                          # every paw at the grid point
    run.xyz[:] = GRID[:, None, :]
    run.status[:] = STATUS["detected"]
    run.xy[:, 1, 0] = np.nan                                                 # camera 2 lost the front right paw
    run.status[:, 1, 0] = STATUS["lost"]
    return run


def test_overlay_projects_through_the_lens_model():
    uv, _ = paw_marks(_run(), WITH_LENS.lens_coefs)
    assert np.abs(uv[:, 1, 0] - SEEN[:, 1]).max() < 0.2
    uv, _ = paw_marks(_run(), WITH_LENS.coefs)                              # the DLT part alone is off
    assert np.abs(uv[:, 1, 0] - SEEN[:, 1]).max() > 1.0


def test_dltdv_export_says_what_it_does_with_the_lens(tmp_path, caplog):
    paths = write_dltdv(_run(), tmp_path, calibration=WITH_LENS)
    assert (tmp_path / "xypts_undistorted.csv") in paths
    assert "Lens distortion" in (tmp_path / "README.txt").read_text()
    assert any("DLTdv8 has no lens model" in r.getMessage() for r in caplog.records)
    und = np.genfromtxt(tmp_path / "xypts_undistorted.csv", delimiter=",", skip_header=1) - 1.0   # 1-based
    seen = np.genfromtxt(tmp_path / "xypts.csv", delimiter=",", skip_header=1) - 1.0
    pt = lambda a, p: a[:, p * 8:(p + 1) * 8].reshape(-1, 4, 2)              # noqa: E731
    np.testing.assert_allclose(pt(seen, 1), SEEN, atol=1e-5)                  # the videos' pixels
    xyz = reconstruct(WITH_LENS.coefs, pt(und, 1))[0]                          # DLTdv8's plain DLT
    assert np.sqrt(np.mean(np.sum((xyz - GRID) ** 2, -1))) < 0.05
    plain = write_dltdv(_run(), tmp_path / "plain", calibration=PLAIN)
    assert not (tmp_path / "plain" / "xypts_undistorted.csv").exists() and len(plain) == len(paths) - 1


@pytest.mark.parametrize("field", ["coefs"])
def test_a_plain_dlt_file_stays_plain(tmp_path, field):
    from labrig.calibrate.io import read_dlt_csv, write_dlt_csv
    p = write_dlt_csv(tmp_path / "DLTcoefs.csv", WITH_LENS.coefs, "upper-left", 700, camera_names=NAMES)
    np.testing.assert_allclose(read_dlt_csv(p, origin="upper-left", height=700), getattr(WITH_LENS, field))


def test_a_camera_without_lens_model_beside_one_with_it():
    """labrig.calibrate.rig stores all-zero rows (f = 0) for the cameras whose fit chose the plain DLT when
    another camera has a lens model; those cameras must project and reconstruct as the plain DLT (they
    gave NaN: the TUI session's tracker could not seed a paw from two clicks, 'cannot seed front_right')."""
    dist = np.zeros((4, 7))
    dist[0] = WITH_LENS.distortion[0]
    coefs = np.array([WITH_LENS.coefs[0], *PLAIN.coefs[1:]])
    mixed = RigCalibration(coefs=coefs, camera_names=NAMES, image_size=(2048, 700), distortion=dist)
    L = _tracker_coefs(mixed)
    np.testing.assert_allclose(project(L[[2, 3]], GRID), project(PLAIN.coefs[[2, 3]], GRID))
    np.testing.assert_allclose(reconstruct(L[[2, 3]], SEEN[:, [2, 3]])[0],
                               reconstruct(PLAIN.coefs[[2, 3]], SEEN[:, [2, 3]])[0])
    xyz = col.xyz_from_views(L, [0, 1], list(SEEN[0, [0, 1]]), None)
    assert np.all(np.isfinite(xyz)) and np.linalg.norm(xyz - GRID[0]) < 1.0, xyz
