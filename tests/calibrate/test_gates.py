"""Point 3 of issue 15 and issue 14's calibration inputs: gates, swapped labels, --force."""
import json

import numpy as np
import pytest

from labrig.geometry.dlt import dlt_from_camera_matrix, project
from labrig.calibrate.gates import check_accept, rig_gates
from labrig.calibrate.io import write_object_csv, write_points_csv
from labrig.calibrate.rig import calibrate_rig
from labrig.cli import main
from labrig.errors import CalibrationError
from tests.calibrate.synth import H, W, lego_object, rig_matrices

X = lego_object()
L = np.array([dlt_from_camera_matrix(P) for P in rig_matrices()])[:2]
UV = np.swapaxes(project(L, X), 0, 1)


def _noisy(seed=0):
    return UV + np.random.default_rng(seed).normal(0, 0.2, UV.shape)


def test_good_fit_passes_and_few_markers_fail():
    _, fits = calibrate_rig(X, _noisy(), ["cam1", "cam2"], (W, H), distortion=False)
    assert all(g.ok for g in rig_gates(fits, (W, H)))
    uv = _noisy()
    uv[1, 10:] = np.nan                                       # cam2 sees 10 markers
    _, fits = calibrate_rig(X, uv, ["cam1", "cam2"], (W, H), distortion=False)
    g = rig_gates(fits, (W, H))
    assert g[0].ok and not g[1].ok and "10 markers used < 12" in g[1].problems[0]
    with pytest.raises(CalibrationError, match="quality gates"):
        check_accept(g, None)
    assert check_accept(g, "only cam1 matters today") == "only cam1 matters today"


def test_swapped_labels_are_flagged_and_refused(tmp_path, capsys):
    uv = _noisy(1)
    uv[0, [3, 17]] = uv[0, [17, 3]]                           # two labels swapped in cam1
    write_object_csv(tmp_path / "obj.csv", X)
    write_points_csv(tmp_path / "p.csv", uv, ["cam1", "cam2"])
    args = ["calibrate", "--object", str(tmp_path / "obj.csv"), "--image", f"cam1={tmp_path / 'a.npy'}",
            "--image", f"cam2={tmp_path / 'b.npy'}", "--points", str(tmp_path / "p.csv"), "--no-detect",
            "--no-distortion", "-o", str(tmp_path / "cal")]   # the gates, not the lens model (13 s a run)
    for n in ("a", "b"):
        np.save(tmp_path / f"{n}.npy", np.zeros((H, W), np.uint8))
    assert main(args) == 1                                          # a failed gate is a data error
    out = capsys.readouterr()
    assert "quality gates" in out.err and "flags marker(s)" in out.err and "Traceback" not in out.err
    assert not (tmp_path / "cal" / "calibration.json").exists()      # not accepted ...
    assert "FAIL" in (tmp_path / "cal" / "report.txt").read_text()  # ... but the report says why
    assert main(args + ["--accept-anyway", "checked by hand"]) == 0
    cal = json.loads((tmp_path / "cal" / "calibration.json").read_text())
    assert cal["override"] == "checked by hand" and cal["gates"][0]["ok"] is False
    capsys.readouterr()
    assert main(args + ["--accept-anyway", "again"]) == 2            # never overwritten without --force
    assert "--force" in capsys.readouterr().err
    assert main(args + ["--accept-anyway", "again", "--force"]) == 0


def test_unfound_markers_say_why():
    uv = _noisy()
    uv[0, 5] = np.nan
    status = [["found"] * 25, ["found"] * 25]
    status[0][5] = "occluded"
    _, fits = calibrate_rig(X, uv, ["cam1", "cam2"], (W, H), status=status, distortion=False)
    assert rig_gates(fits, (W, H))[0].unfound == {"occluded": [6]}
