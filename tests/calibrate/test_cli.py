"""`labrig calibrate` end to end on synthetic Bayer images, plus convert/import/export/attach."""
import json

import cv2
import numpy as np
import pytest

from labrig.geometry.dlt import dlt_from_camera_matrix, project, reconstruct
from labrig.calibrate.io import read_dlt_csv, write_object_csv, write_points_csv
from labrig.geometry.calibration import RigCalibration
from labrig.cli import main
from tests.calibrate.synth import H, W, ball_radii, lego_object, mosaic_rggb, render_balls, rig_matrices

X = lego_object()
L = np.array([dlt_from_camera_matrix(P) for P in rig_matrices()])[:2]
UV = np.swapaxes(project(L, X), 0, 1)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("cal")
    rng = np.random.default_rng(2)
    write_object_csv(d / "obj.csv", X)
    seeds = np.full((2, 25, 2), np.nan)
    for c in range(2):
        cv2.imwrite(str(d / f"cam{c + 1}.png"), mosaic_rggb(render_balls(UV[c], ball_radii(L[c], X), rng=rng)))
        idx = rng.choice(25, 6, replace=False)
        seeds[c, idx] = UV[c, idx] + rng.normal(0.0, 1.5, (6, 2))
    write_points_csv(d / "seeds.csv", seeds, ["cam1", "cam2"])
    return d


def _calibrate(d, out, *extra):
    return main(["calibrate", "--object", str(d / "obj.csv"), "--image", f"cam1={d / 'cam1.png'}",
                 "--image", f"cam2={d / 'cam2.png'}", "--points", str(d / "seeds.csv"), "-o", str(out), *extra])


def test_calibrate_writes_a_calibration_directory(inputs, tmp_path, capsys):
    out = tmp_path / "caldir"
    assert _calibrate(inputs, out) == 0
    assert "cam1: 25 markers" in capsys.readouterr().out
    for f in ("DLTcoefs.csv", "calibration.json", "points.csv", "report.txt", "report_cam1.png", "report_cam2.png"):
        assert (out / f).exists(), f
    cal = RigCalibration.from_json((out / "calibration.json").read_text())
    assert cal.image_size == (W, H) and cal.rms.max() < 0.15
    coefs = read_dlt_csv(out / "DLTcoefs.csv", "upper-left")
    np.testing.assert_allclose(coefs, cal.coefs)
    assert np.abs(project(coefs, X) - np.swapaxes(UV, 0, 1)).max() < 0.2
    assert "3D: markers reconstructed from >= 2 cameras: 25" in (out / "report.txt").read_text()

    # convert to lower-left and back: identical reconstructions
    assert main(["calibrate", "convert", str(out), "--to-origin", "lower-left", "-o", str(tmp_path / "ll.csv")]) == 0
    assert json.loads((tmp_path / "ll.csv.convention.json").read_text())["image_height"] == H
    assert main(["calibrate", "import", str(tmp_path / "ll.csv"), "--origin", "lower-left", "--size", "2048x700",
                 "-o", str(tmp_path / "imp")]) == 0
    back = RigCalibration.from_json((tmp_path / "imp" / "calibration.json").read_text())
    uv = np.swapaxes(UV, 0, 1)
    np.testing.assert_allclose(reconstruct(back.coefs, uv)[0], reconstruct(cal.coefs, uv)[0], atol=1e-9)

    assert main(["calibrate", "export-anipose", str(out), "-o", str(tmp_path / "calibration.toml")]) == 0
    assert "[cam_1]" in (tmp_path / "calibration.toml").read_text()


def test_bad_inputs_give_one_line_errors(inputs, tmp_path, capsys):
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((600, 2048), np.uint8))
    rc = main(["calibrate", "--object", str(inputs / "obj.csv"), "--image", f"cam1={inputs / 'cam1.png'}",
               "--image", f"cam2={small}", "--points", str(inputs / "seeds.csv"), "-o", str(tmp_path / "x")])
    assert rc == 1 and "image is 2048x600, expected 2048x700" in capsys.readouterr().err
    few = tmp_path / "few.csv"
    few.write_text("camera,marker,x,y\n" + "".join(f"cam1,{m + 1},{UV[0, m, 0]},{UV[0, m, 1]}\n" for m in range(5))
                   + "".join(f"cam2,{m + 1},{UV[1, m, 0]},{UV[1, m, 1]}\n" for m in range(8)))
    assert main(["calibrate", "--object", str(inputs / "obj.csv"), "--image", f"cam1={inputs / 'cam1.png'}",
                 "--image", f"cam2={inputs / 'cam2.png'}", "--points", str(few), "-o", str(tmp_path / "y")]) == 1
    assert "camera cam1: only 5 markers marked" in capsys.readouterr().err
    assert main(["calibrate", "convert", str(inputs / "obj.csv"), "--to-origin", "lower-left", "-o", "z.csv"]) == 2
    assert "--origin" in capsys.readouterr().err


@pytest.mark.parametrize("case, message", [
    ("black", "no ball found at any marked point"),
    ("junk_npy", "not a numpy array file"),
    ("missing", "no such image file"),
    ("negative_snap", "snap distance must be a positive"),
])
def test_bad_images_and_options_give_one_line_errors(inputs, tmp_path, capsys, case, message):
    img, extra = inputs / "cam1.png", []
    if case == "black":
        img = tmp_path / "black.png"
        cv2.imwrite(str(img), np.zeros((H, W), np.uint8))
    elif case == "junk_npy":
        img = tmp_path / "junk.npy"
        img.write_text("junk")
    elif case == "missing":
        img = tmp_path / "nothere.png"
    else:
        extra = ["--snap-px", "-5"]
    rc = main(["calibrate", "--object", str(inputs / "obj.csv"), "--image", f"cam1={img}",
               "--image", f"cam2={inputs / 'cam2.png'}", "--points", str(inputs / "seeds.csv"),
               "-o", str(tmp_path / "x"), *extra])
    err = capsys.readouterr().err
    usage = case == "negative_snap"        # a bad option is a usage error (2), a bad image a data error (1)
    assert rc == (2 if usage else 1) and message in err and "Traceback" not in err


def test_manual_marking_fallback(inputs, tmp_path):
    full = tmp_path / "all.csv"
    rng = np.random.default_rng(9)
    write_points_csv(full, UV + rng.normal(0.0, 0.3, UV.shape), ["cam1", "cam2"])
    out = tmp_path / "manual"
    assert main(["calibrate", "--object", str(inputs / "obj.csv"), "--image", f"cam1={inputs / 'cam1.png'}",
                 "--image", f"cam2={inputs / 'cam2.png'}", "--points", str(full), "--no-detect",
                 "-o", str(out)]) == 0
    cal = RigCalibration.from_json((out / "calibration.json").read_text())
    assert 0.15 < cal.rms.min() and cal.rms.max() < 0.45       # the click noise, not the detector's
    assert "marked" in (out / "report.txt").read_text()


def test_attach_to_a_trial(inputs, tmp_path):
    from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, open_trial
    out = tmp_path / "caldir"
    assert _calibrate(inputs, out) == 0
    w = TrialWriter.create(tmp_path / "t.h5", cameras=[CameraSpec("cam1", W, H), CameraSpec("cam2", W, H)],
                           n_frames=2, rate_hz=250.0, meta=TrialMeta("m1", "s1", "t1", "rig"))
    path = w.close(complete=True)
    # a calibration of another image size is refused: its pixels are not the trial's pixels
    w = TrialWriter.create(tmp_path / "small.h5", cameras=[CameraSpec("cam1", 64, 32), CameraSpec("cam2", 64, 32)],
                           n_frames=2, rate_hz=250.0, meta=TrialMeta("m1", "s1", "t2", "rig"))
    small = w.close(complete=True)
    assert main(["calibrate", "attach", str(small), str(out)]) == 1
    with open_trial(small) as r:
        assert r.calibration is None
    assert main(["calibrate", "attach", str(path), str(out)]) == 0
    with open_trial(path) as r:
        got = r.calibration
    np.testing.assert_allclose(got.coefs, RigCalibration.from_json((out / "calibration.json").read_text()).coefs)
