"""Gait diagram (stance from 3D, PNG) and overlay video (marks, MJPG read back)."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from labrig.errors import TrackingError
from labrig.export.gait import STANCE, SWING, UNKNOWN, COLORS_BGR, draw_gait_diagram, gait_summary, \
    stance_phases, write_gait
from labrig.export.overlay import FILLED, HOLLOW, NONE, PAW_BGR, paw_marks, render_frame, write_overlay
from labrig.store.tracks import STATUS
from labrig.store.trial import open_trial, write_tracking_run
from tests.export import synth


def test_stance_matches_the_true_gait():
    xyz, truth = synth.gait(500)
    phase = stance_phases(xyz, synth.RATE)
    assert phase.shape == (500, 4) and set(np.unique(phase)) <= {STANCE, SWING}
    agree = (phase == STANCE) == truth
    assert agree.mean() > 0.95
    s = gait_summary(phase, synth.RATE)
    assert s["front_right"]["duty_factor"] == pytest.approx(0.6, abs=0.05)
    assert s["hind_left"]["stride_period_s"] == pytest.approx(50 / synth.RATE, rel=0.05)


def test_stance_gaps_and_bad_input():
    xyz, _ = synth.gait(300)
    xyz[100:140, 1] = np.nan                            # long gap: unknown
    xyz[200:203, 2] = np.nan                            # short gap: bridged
    phase = stance_phases(xyz, synth.RATE)
    assert np.all(phase[100:140, 1] == UNKNOWN)
    assert np.all(phase[200:203, 2] != UNKNOWN)
    assert np.all(stance_phases(np.full((50, 4, 3), np.nan), 250.0) == UNKNOWN)
    with pytest.raises(TrackingError):
        stance_phases(np.zeros((10, 4)), 250.0)
    with pytest.raises(TrackingError):
        stance_phases(xyz, 0.0)


def test_gait_png_size_and_content(tmp_path):
    xyz, _ = synth.gait(400)
    xyz[300:, 3] = np.nan
    path, summary = write_gait(xyz, synth.RATE, tmp_path / "g" / "gait.png", width=900, title="test")
    img = cv2.imread(str(path))
    assert img.shape == draw_gait_diagram(stance_phases(xyz, synth.RATE), synth.RATE, width=900).shape
    assert img.shape[1] == 900 and img.shape[0] == 44 + 4 * 36 + 3 * 10 + 56
    for code in (STANCE, SWING, UNKNOWN):
        assert np.all(img == COLORS_BGR[code], axis=-1).sum() > 500
    row4 = img[44 + 3 * 46 + 18, 70 + int(0.8 * 810):70 + 810 - 2]   # HL row after frame 300: unknown (grey)
    assert np.all(row4 == COLORS_BGR[UNKNOWN])
    assert summary["hind_left"]["known_fraction"] == pytest.approx(0.75, abs=0.01)


def test_paw_marks_filled_hollow_and_projected():
    calib = synth.calibration()
    run = synth.tracking_run(30, calib=calib)
    uv, kind = paw_marks(run, calib.coefs)
    assert np.all(kind[run.status == STATUS["detected"]] == FILLED)
    assert np.all(kind[run.status == STATUS["remapped"]] == HOLLOW)
    assert kind[11, 2, 2] == HOLLOW                       # lost in cam3, drawn at the projected 3D point
    assert np.all(kind[20, 3] == NONE)                    # missing frame: nothing
    uv0, kind0 = paw_marks(run, None)
    assert kind0[11, 2, 2] == NONE


def test_render_frame_draws_filled_and_hollow_circles():
    uv = np.array([[[40.0, 40.0], [120.0, 40.0], [0, 0], [0, 0]]])
    kind = np.array([[FILLED, HOLLOW, NONE, NONE]])
    img = render_frame([synth.frame_rgb(0, 0)], uv, kind, [False], [0], ["cam1"], (synth.W, synth.H), 1.0, 0)
    assert img.shape == (synth.H, synth.W, 3)
    assert tuple(img[40, 40]) == PAW_BGR[0]               # filled centre
    assert tuple(img[40, 120]) != PAW_BGR[1]              # hollow centre keeps the image
    ring = img[33:48, 113:128].reshape(-1, 3)
    assert np.any(np.all(ring == PAW_BGR[1], axis=-1))
    montage = render_frame([synth.frame_rgb(c, 0) for c in range(4)], np.zeros((4, 4, 2)),
                           np.zeros((4, 4), np.uint8), [False, False, True, False], [0, 1, 2, 3],
                           ["a", "b", "c", "d"], (synth.W, synth.H), 0.5, 0)
    assert montage.shape == (synth.H, synth.W, 3)


@pytest.fixture
def tracked_trial(tmp_path):
    path = synth.make_trial(tmp_path / "t.h5", n_frames=30)
    write_tracking_run(path, synth.tracking_run(30))
    return path


def test_overlay_video_reads_back(tmp_path, tracked_trial):
    run = synth.tracking_run(30)
    with open_trial(tracked_trial) as r:
        out, n = write_overlay(r, run, tmp_path / "v.avi", frames=slice(2, 27))
        single, n1 = write_overlay(r, run, tmp_path / "c2.avi", camera="cam2", fps=50)
        with pytest.raises(TrackingError, match="no camera"):
            write_overlay(r, run, tmp_path / "x.avi", camera="cam9")
        with pytest.raises(TrackingError, match="does not match"):
            write_overlay(r, synth.tracking_run(20), tmp_path / "x.avi")
    for path, frames, size in ((out, 25, (synth.W, synth.H)), (single, 30, (synth.W, synth.H))):
        cap = cv2.VideoCapture(str(path))
        assert cap.isOpened()
        assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == frames
        count = 0
        while True:
            ok, img = cap.read()
            if not ok:
                break
            assert (img.shape[1], img.shape[0]) == size
            count += 1
        cap.release()
        assert count == frames
    assert n == 25 and n1 == 30


def test_stance_agrees_with_the_simulated_rigs_gait():
    from labrig.sim.rig import SimRig
    truth = SimRig(seed=1, n_frames=400).truth          # ground truth only: nothing rendered
    phase = stance_phases(truth.xyz, 250.0)
    agree = ((phase == STANCE) == truth.stance).mean(axis=0)
    assert np.all(agree > 0.93), agree
