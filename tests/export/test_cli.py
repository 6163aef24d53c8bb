"""labrig export end to end through the CLI, on a small trial file with a stored run."""
from __future__ import annotations

import cv2
import pandas as pd

from labrig.cli import main
from labrig.store.trial import write_tracking_run
from tests.export import synth


def test_export_every_format(tmp_path, capsys):
    path = synth.make_trial(tmp_path / "t.h5", n_frames=30)
    write_tracking_run(path, synth.tracking_run(30))
    second = synth.tracking_run(30)
    second.method = "slic2d"
    write_tracking_run(path, second)
    out = tmp_path / "out"
    assert main(["export", str(path), "--format", "all", "-o", str(out), "--frames", "0:10"]) == 0
    for name in ("tracks2d.csv", "tracks3d.csv", "xypts.csv", "xyzpts.csv", "xyzres.csv", "DLTcoefs.csv",
                 "cam1_labrig_slic2d.csv", "gait.png", "gait.csv", "overlay_montage.avi"):
        assert (out / name).is_file(), name
    assert cv2.imread(str(out / "gait.png")) is not None
    assert main(["export", str(path), "--format", "dlc", "--run", "run_001", "-o", str(tmp_path / "o1")]) == 0
    assert (tmp_path / "o1" / "cam4_labrig_full.csv").is_file()
    assert len(pd.read_csv(out / "gait.csv")) == 30


def test_export_errors_are_one_line(tmp_path, capsys):
    path = synth.make_trial(tmp_path / "t.h5", n_frames=5, missing=())
    assert main(["export", str(path), "--format", "tidy", "-o", str(tmp_path / "o")]) == 2
    assert "no tracking runs" in capsys.readouterr().err
    write_tracking_run(path, synth.tracking_run(5))
    assert main(["export", str(path), "--format", "tidy", "--run", "run_009", "-o", str(tmp_path / "o")]) == 2
    assert "run_009" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "nope.h5"), "--format", "tidy"]) == 2
    assert main(["export", str(path), "--format", "gait", "--frames", "a:b"]) == 2
    capsys.readouterr()
    # a range past the run, or reversed, selects nothing: say so (was a cryptic array-shape error)
    assert main(["export", str(path), "--format", "gait", "--frames", "100:200", "-o", str(tmp_path / "g")]) == 2
    assert "select no frame of this 5-frame run" in capsys.readouterr().err
    assert main(["export", str(path), "--format", "video", "--frames", "4:2", "-o", str(tmp_path / "v")]) == 2
    assert "select no frame" in capsys.readouterr().err
    # tables hold every frame; --frames there was silently ignored
    assert main(["export", str(path), "--format", "tidy", "--frames", "0:2", "-o", str(tmp_path / "t")]) == 2
    assert "--frames applies to gait and video only" in capsys.readouterr().err
