"""labrig sim -o DIR writes trial, truth, calibration, and image folders or videos."""
from __future__ import annotations

import csv

import cv2
import numpy as np
import pytest

from labrig.cli import main
from labrig.sim.rig import SimRig
from labrig.sim.truth import GroundTruth


def test_sim_command_writes_everything(tmp_path):
    out = tmp_path / "s"
    assert main(["sim", "-o", str(out), "--frames", "3", "--images", "-q"]) == 0
    t = GroundTruth.load_npz(out / "truth.npz")
    assert t.xyz.shape == (3, 4, 3)
    for n in ("cam1", "cam2", "cam3", "cam4"):
        cal = cv2.imread(str(out / "calibration" / f"{n}.png"), cv2.IMREAD_UNCHANGED)
        assert cal.shape == (700, 2048) and cal.dtype == np.uint8
        frames = sorted((out / "images" / n).glob("*.png"))
        assert len(frames) == 3
    rig = SimRig(seed=0, n_frames=3)
    np.testing.assert_array_equal(cv2.imread(str(out / "images" / "cam2" / "frame_000001.png"), cv2.IMREAD_UNCHANGED),
                                  rig.render_bayer(1, 1))
    with open(out / "calibration" / "markers.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 100 and set(rows[0]) >= {"camera", "marker", "x", "y"}
    assert abs(float(rows[0]["x"]) - rig.marker_uv[0, 0, 0]) < 1e-3
    assert (out / "calibration" / "lego_object.csv").read_text().startswith("x,y,z")
    assert (out / "events.csv").read_text().startswith("frame,kind,camera,paws")

    from labrig.store.trial import open_trial
    r = open_trial(out / "trial.h5")
    assert r.complete and r.n_frames == 3 and [c.name for c in r.cameras] == rig.camera_names
    np.testing.assert_array_equal(r.raw(0, 2), rig.render_bayer(0, 2))
    np.testing.assert_allclose(r.calibration.coefs, rig.calibration.coefs)
    # the exposure each camera recorded, as labrig.acquire's recorder stores it (the rig config's cameras), matching
    # the blur rendered: none here, a short exposure
    assert [(c["name"], c["exposure_us"]) for c in r.rig_config["cameras"]] == [(n, 100.0) for n in rig.camera_names]


def test_the_recorded_exposure_matches_the_rendered_blur():
    """Motion blur renders the paw over a quarter frame either side of the frame's instant: half a frame period's
    exposure, 2000 us at 250 Hz (the sharp render records a short one, above)."""
    assert SimRig(seed=1, n_frames=1, family="brown-blue-blur").exposure_us == 2000.0
    assert SimRig(seed=1, n_frames=1, rate_hz=125.0, motion_blur=True).exposure_us == 4000.0
    assert SimRig(seed=1, n_frames=1, family="brown-green-trot").exposure_us == 100.0


def test_sim_command_video_and_refusal(tmp_path, capsys):
    out = tmp_path / "v"
    assert main(["sim", "-o", str(out), "--frames", "2", "--video", "--no-trial", "-q"]) == 0
    cap = cv2.VideoCapture(str(out / "video" / "cam3.avi"))
    n = 0
    while cap.grab():
        n += 1
    assert n == 2
    assert not (out / "trial.h5").exists()
    assert main(["sim", "-o", str(tmp_path / "w"), "--frames", "0", "-q"]) == 2
    assert "--frames" in capsys.readouterr().err


@pytest.mark.parametrize("flag", ["--images", "--video"])
def test_images_and_video_are_exclusive(tmp_path, flag):
    with pytest.raises(SystemExit):
        main(["sim", "-o", str(tmp_path), "--images", "--video"])


def test_sim_command_lists_events(tmp_path, capsys):
    assert main(["sim", "-o", str(tmp_path / "e"), "--frames", "40", "--no-trial", "-q", "--list-events"]) == 0
    out = capsys.readouterr().out
    t = GroundTruth.load_npz(tmp_path / "e" / "truth.npz")
    assert len(t.events) > 0
    assert sum(1 for line in out.splitlines() if line.endswith("frames")) == len(t.events)
