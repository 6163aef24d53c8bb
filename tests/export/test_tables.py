"""tidy / DLTdv8 / DLC exports: exact headers, NaN handling, the 1-based round trip."""
from __future__ import annotations

import csv

import numpy as np
import pandas as pd
import pytest

from labrig.geometry.dlt import project, reconstruct
from labrig.conventions import PAWS
from labrig.errors import TrackingError
from labrig.export.dlc import HDF_KEY, LIKELIHOOD, dlc_table, have_pytables, read_dlc_csv, write_dlc
from labrig.export.dltdv import write_dltdv, xypts_header
from labrig.export.tidy import write_tidy
from labrig.store.tracks import STATUS
from tests.export import synth


@pytest.fixture(scope="module")
def calib():
    return synth.calibration()


@pytest.fixture(scope="module")
def run(calib):
    return synth.tracking_run(40, calib=calib)


def test_tidy_2d_and_3d_contents(tmp_path, run):
    p2, p3, readme = write_tidy(run, tmp_path)
    lines = p2.read_text().splitlines()
    assert lines[0] == "frame,camera,paw,x,y,status,score"
    assert len(lines) == 1 + 40 * 4 * 4
    t = pd.read_csv(p2)
    row = t[(t.frame == 6) & (t.camera == "cam1") & (t.paw == "front_right")].iloc[0]
    assert row.status == "predicted"
    assert row.x == pytest.approx(run.xy[6, 0, 0, 0], abs=1e-4)
    assert row.y == pytest.approx(run.xy[6, 0, 0, 1], abs=1e-4)
    lost = t[(t.frame == 11) & (t.camera == "cam3") & (t.paw == "front_left")].iloc[0]
    assert lost.status == "lost" and np.isnan(lost.x) and np.isnan(lost.score)
    raw = [r for r in csv.reader(p2.open()) if r[0] == "11" and r[1] == "cam3" and r[2] == "front_left"][0]
    assert raw[3:5] == ["", ""]                      # empty field = no value
    assert (t.status == "missing_frame").sum() == 4
    assert (t.status == "remapped").sum() == 40 * 4 * 2 - 2       # two overridden by the missing frame
    lines3 = p3.read_text().splitlines()
    assert lines3[0] == "frame,paw,X,Y,Z,residual"
    t3 = pd.read_csv(p3)
    assert len(t3) == 40 * 4 and list(t3.paw[:4]) == list(PAWS)
    np.testing.assert_allclose(t3[["X", "Y", "Z"]].to_numpy(), run.xyz.reshape(-1, 3), atol=1e-4)
    assert "0-based" in readme.read_text()


def test_dltdv_headers_and_nan(tmp_path, run, calib):
    paths = write_dltdv(run, tmp_path, calibration=calib)
    names = {p.name for p in paths}
    assert {"xypts.csv", "xyzpts.csv", "xyzres.csv", "DLTcoefs.csv", "README.txt"} <= names
    header = (tmp_path / "xypts.csv").read_text().splitlines()[0].split(",")
    assert header[:6] == ["pt1_cam1_X", "pt1_cam1_Y", "pt1_cam2_X", "pt1_cam2_Y", "pt1_cam3_X", "pt1_cam3_Y"]
    assert header[-2:] == ["pt4_cam4_X", "pt4_cam4_Y"] and len(header) == 32
    assert header == xypts_header(4)
    assert (tmp_path / "xyzpts.csv").read_text().splitlines()[0] == \
        "pt1_X,pt1_Y,pt1_Z,pt2_X,pt2_Y,pt2_Z,pt3_X,pt3_Y,pt3_Z,pt4_X,pt4_Y,pt4_Z"
    assert (tmp_path / "xyzres.csv").read_text().splitlines()[0] == "pt1_dltres,pt2_dltres,pt3_dltres,pt4_dltres"
    rows = (tmp_path / "xypts.csv").read_text().splitlines()
    assert len(rows) == 1 + 40
    cells = rows[1 + 11].split(",")                  # frame 11: cam3 front_left (pt3) lost
    col = header.index("pt3_cam3_X")
    assert cells[col] == "NaN" and cells[col + 1] == "NaN"
    assert cells[header.index("pt3_cam4_X")] != "NaN"
    frame20 = rows[1 + 20].split(",")                 # cam4 missing frame: every pt{i}_cam4 is NaN
    assert all(frame20[header.index(f"pt{i}_cam4_{a}")] == "NaN" for i in range(1, 5) for a in "XY")
    xy = pd.read_csv(tmp_path / "xypts.csv").to_numpy()
    np.testing.assert_allclose(xy[6, header.index("pt1_cam1_X")], run.xy[6, 0, 0, 0] + 1, atol=1e-5)
    np.testing.assert_allclose(xy[6, header.index("pt1_cam1_Y")], run.xy[6, 0, 0, 1] + 1, atol=1e-5)
    readme = (tmp_path / "README.txt").read_text()
    assert "pt1 = front_right" in readme and "pt4 = hind_left" in readme and "x + 1" in readme


def test_dltdv_coefficients_one_based_round_trip(tmp_path, run, calib):
    write_dltdv(run, tmp_path, calibration=calib)
    rows = list(csv.reader((tmp_path / "DLTcoefs.csv").open()))
    assert len(rows) == 11 and all(len(r) == 4 for r in rows)
    L1 = np.array(rows, dtype=float).T                                  # (C, 11), DLTdv's convention
    # Derived independently: u + 1 = ((L1+L9)X + (L2+L10)Y + (L3+L11)Z + L4 + 1) / D.
    L0 = calib.coefs
    expect = L0.copy()
    expect[:, 0:3] += L0[:, 8:11]; expect[:, 3] += 1
    expect[:, 4:7] += L0[:, 8:11]; expect[:, 7] += 1
    np.testing.assert_allclose(L1, expect, rtol=1e-12, atol=1e-12)
    X = np.random.default_rng(1).uniform(-30, 30, (50, 3))
    np.testing.assert_allclose(project(L1, X), project(L0, X) + 1.0, atol=1e-9)
    # Reconstructing the exported 1-based xypts with the exported coefficients gives the same 3D points.
    xy1 = pd.read_csv(tmp_path / "xypts.csv").to_numpy().reshape(40, 4, 4, 2)  # (F, P, C, 2)
    xyz1, res1, _ = reconstruct(L1, xy1)
    xyz0 = pd.read_csv(tmp_path / "xyzpts.csv").to_numpy().reshape(40, 4, 3)
    np.testing.assert_allclose(xyz1, xyz0, atol=1e-3)
    np.testing.assert_allclose(xyz1, run.xyz, atol=1e-3)
    res0 = pd.read_csv(tmp_path / "xyzres.csv").to_numpy()
    np.testing.assert_allclose(res1, res0, atol=1e-3)


def test_dltdv_without_calibration_and_camera_mismatch(tmp_path, run, calib):
    paths = write_dltdv(run, tmp_path / "a")
    assert not any(p.name == "DLTcoefs.csv" for p in paths)
    assert "no DLT coefficients" in (tmp_path / "a" / "README.txt").read_text()
    bad = type(calib)(coefs=calib.coefs[:3], camera_names=calib.camera_names[:3], image_size=(synth.W, synth.H))
    with pytest.raises(TrackingError, match="3 cameras"):
        write_dltdv(run, tmp_path / "b", calibration=bad)


def test_dlc_tables_read_back(tmp_path, run):
    paths = write_dlc(run, tmp_path, scorer="labrigTest")
    csvs = sorted(p for p in paths if p.suffix == ".csv")
    assert [p.name for p in csvs] == [f"cam{i}_labrigTest.csv" for i in range(1, 5)]
    head = csvs[0].read_text().splitlines()[:3]
    assert head[0].startswith("scorer,labrigTest") and head[1].startswith("bodyparts,front_right,front_right")
    assert head[2].startswith("coords,x,y,likelihood,x,y,likelihood")
    df = read_dlc_csv(csvs[2])                                            # cam3
    assert df.columns.names == ["scorer", "bodyparts", "coords"]
    assert list(df.columns.get_level_values(1).unique()) == list(PAWS)
    assert len(df) == 40
    sub = df["labrigTest"]["front_left"]
    np.testing.assert_allclose(sub["x"].to_numpy()[:10], run.xy[:10, 2, 2, 0], atol=1e-4)
    assert np.isnan(sub["x"][11]) and sub["likelihood"][11] == 0.0         # lost
    assert df["labrigTest"]["front_right"]["likelihood"][0] == LIKELIHOOD["remapped"]
    assert sub["likelihood"][0] == LIKELIHOOD["detected"]
    pd.testing.assert_frame_equal(df, dlc_table(run, 2, "labrigTest"), check_dtype=False,
                                  check_index_type=False)
    readme = (tmp_path / "README.txt").read_text()
    if have_pytables():
        h5 = [p for p in paths if p.suffix == ".h5"]
        assert len(h5) == 4
        back = pd.read_hdf(h5[2], HDF_KEY)
        np.testing.assert_allclose(back.to_numpy(), df.to_numpy(), equal_nan=True)
    else:
        assert not any(p.suffix == ".h5" for p in paths)
        assert "PyTables is not installed" in readme
        with pytest.raises(TrackingError, match="pip install tables"):
            write_dlc(run, tmp_path / "x", hdf5=True)


def test_dlc_likelihood_by_status(run):
    df = dlc_table(run, 0, "s")["s"]
    lk = df.xs("likelihood", level="coords", axis=1).to_numpy()
    st = run.status[:, 0]
    assert np.all(lk[st == STATUS["detected"]] == 1.0)
    assert np.all(lk[st == STATUS["predicted"]] == 0.5)
    assert np.all(lk[st == STATUS["corrected"]] == 1.0)
    with pytest.raises(TrackingError):
        dlc_table(run, 4, "s")
