"""Coefficient CSVs in both origins, object and points files, anipose export."""
import tomllib

import cv2
import numpy as np
import pytest

from labrig.calibrate.anipose import anipose_export_error, anipose_toml
from labrig.geometry.dlt import dlt_from_camera_matrix, project, reconstruct
from labrig.calibrate.io import (flip_origin, read_dlt_csv, read_object_csv, read_points_csv, shift_pixels,
                                 write_dlt_csv, write_object_csv, write_points_csv)
from labrig.geometry.calibration import RigCalibration
from labrig.errors import CalibrationError
from tests.calibrate.synth import H, W, lego_object, rig_matrices

X = lego_object()
L = np.array([dlt_from_camera_matrix(P) for P in rig_matrices()])
NAMES = ["cam1", "cam2", "cam3", "cam4"]


def test_lower_left_is_exactly_v_equals_h_minus_y():
    ll = flip_origin(L, H)
    a, b = project(L, X), project(ll, X)
    np.testing.assert_allclose(b[..., 0], a[..., 0], atol=1e-9)
    np.testing.assert_allclose(b[..., 1], H - a[..., 1], atol=1e-9)
    np.testing.assert_allclose(flip_origin(ll, H), L, rtol=1e-12, atol=1e-12)


def test_one_based_pixels():
    np.testing.assert_allclose(project(shift_pixels(L, 1, 1), X), project(L, X) + 1.0, atol=1e-9)


@pytest.mark.parametrize("origin", ["upper-left", "lower-left"])
@pytest.mark.parametrize("base", [0, 1])
def test_round_trip_gives_identical_reconstructions(tmp_path, origin, base):
    path = tmp_path / "DLTcoefs.csv"
    write_dlt_csv(path, L, origin, H, base)
    rows = path.read_text().strip().splitlines()
    assert len(rows) == 11 and all(len(r.split(",")) == 4 for r in rows)   # 11 x N, no header
    back = read_dlt_csv(path, origin, H, base)
    uv = project(L, X) + np.random.default_rng(0).normal(0, 0.3, (25, 4, 2))
    a, ra, _ = reconstruct(L, uv)
    b, rb, _ = reconstruct(back, uv)
    np.testing.assert_allclose(b, a, atol=1e-9)
    np.testing.assert_allclose(rb, ra, atol=1e-9)
    if origin == "lower-left" and base == 0:      # the file really is in the foreign convention
        raw = np.loadtxt(path, delimiter=",").T
        np.testing.assert_allclose(project(raw, X)[..., 1], H - project(L, X)[..., 1], atol=1e-8)


def test_sidecar_refuses_the_wrong_origin(tmp_path):
    path = tmp_path / "c.csv"
    write_dlt_csv(path, L, "lower-left", H)
    with pytest.raises(CalibrationError, match="sidecar says origin=lower-left"):
        read_dlt_csv(path, "upper-left", H)


def test_foreign_csv_without_sidecar_and_bad_csvs(tmp_path):
    p = tmp_path / "argus-dlt-coefficients.csv"
    np.savetxt(p, flip_origin(L, H).T, delimiter=",")
    np.testing.assert_allclose(read_dlt_csv(p, "lower-left", H), L, rtol=1e-9, atol=1e-9)
    with pytest.raises(CalibrationError, match="image height"):
        read_dlt_csv(p, "lower-left", None)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(["1,2"] * 10))
    with pytest.raises(CalibrationError, match="11 rows, found 10"):
        read_dlt_csv(bad, "upper-left")
    bad.write_text("cam1,cam2\n" + "\n".join(["1,2"] * 10))
    with pytest.raises(CalibrationError, match="no header"):
        read_dlt_csv(bad, "upper-left")
    with pytest.raises(CalibrationError, match="origin must be one of"):
        read_dlt_csv(p, "bottom-left", H)


def test_object_file(tmp_path):
    p = write_object_csv(tmp_path / "obj.csv", X)
    np.testing.assert_array_equal(read_object_csv(p), X)
    p.write_text("\n".join(",".join(map(str, r)) for r in X))
    with pytest.raises(CalibrationError, match="header row"):
        read_object_csv(p)
    p.write_text("x,y,z\n" + "\n".join(f"{a},{b}" for a, b, _ in X))
    with pytest.raises(CalibrationError, match="line 2: expected 3 columns"):
        read_object_csv(p)
    p.write_text("x,y,z\n" + "\n".join(f"{a},{b},0" for a, b, _ in X))
    with pytest.raises(CalibrationError, match="coplanar"):
        read_object_csv(p)
    p.write_text("x,y,z\n1,2,nan\n" + "\n".join(",".join(map(str, r)) for r in X))
    with pytest.raises(CalibrationError, match="NaN"):
        read_object_csv(p)


def test_points_file(tmp_path):
    uv = np.swapaxes(project(L, X), 0, 1)
    uv[1, 3] = np.nan
    p = write_points_csv(tmp_path / "pts.csv", uv, NAMES)
    back = read_points_csv(p, NAMES, 25)
    np.testing.assert_allclose(back, uv, atol=1e-4)
    assert np.isnan(back[1, 3]).all()
    p.write_text("camera,marker,x,y\ncam1,3,10,20\n1,3,11,21\n")   # camera by number
    with pytest.raises(CalibrationError, match="marker 3 of cam1 given twice"):
        read_points_csv(p, NAMES, 25)
    p.write_text("cam9,3,10,20\n")
    with pytest.raises(CalibrationError, match="unknown camera 'cam9'"):
        read_points_csv(p, NAMES, 25)
    p.write_text("cam1,26,10,20\n")
    with pytest.raises(CalibrationError, match="outside 1..25"):
        read_points_csv(p, NAMES, 25)
    p.write_text("cam1,2,nan,20\n")
    with pytest.raises(CalibrationError, match="NaN"):
        read_points_csv(p, NAMES, 25)


def test_anipose_toml_projects_like_the_dlt():
    cal = RigCalibration(coefs=L, camera_names=NAMES, image_size=(W, H), object_points=X)
    doc = tomllib.loads(anipose_toml(cal))
    assert doc["cam_2"]["name"] == "cam3" and doc["cam_2"]["size"] == [W, H]
    for c in range(4):
        cam = doc[f"cam_{c}"]
        uv, _ = cv2.projectPoints(X.reshape(-1, 1, 3), np.array(cam["rotation"]), np.array(cam["translation"]),
                                  np.array(cam["matrix"]), np.array(cam["distortions"]))
        np.testing.assert_allclose(uv.reshape(-1, 2), project(L[c], X), atol=1e-6)
    assert anipose_export_error(cal).max() < 1e-6          # synthetic cameras have no skew


def test_one_based_lower_left_definition(tmp_path):
    p = write_dlt_csv(tmp_path / "m.csv", L, "lower-left", H, pixel_base=1)
    raw = np.loadtxt(p, delimiter=",").T
    a, b = project(L, X), project(raw, X)
    np.testing.assert_allclose(b[..., 0], a[..., 0] + 1, atol=1e-8)
    np.testing.assert_allclose(b[..., 1], H - a[..., 1] + 1, atol=1e-8)
