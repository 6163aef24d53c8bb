"""Plain videos, DeepLabCut .h5, SLEAP .slp and NWB read back by each tool's own reader."""
from __future__ import annotations

import datetime as _dt
import os
from pathlib import Path

import numpy as np

from labrig.export.video import read_video
import nwbinspector
import pandas as pd
import pynwb
import pytest
import sleap_io as sio

from labrig.conventions import PAWS
from labrig.export.api import export_trial
from labrig.export.dlc import HDF_KEY, LIKELIHOOD
from labrig.store.trial import open_trial, write_tracking_run
from tests.export import synth

N = 30
GAIN = 1 / 250.0 * (1 + 20e-6)     # a box clock 20 ppm slow


@pytest.fixture
def trial(tmp_path):
    start = _dt.datetime.now(_dt.timezone.utc).timestamp()     # the trial's start_time is "now" too
    path = synth.make_trial(tmp_path / "m1_t1.h5", n_frames=N,
                            clock={"gain": GAIN, "offset": start + 0.5, "first_pulse_phase": 0.0})
    run = synth.tracking_run(N)
    write_tracking_run(path, run)
    return path, run


@pytest.mark.parametrize("codec, tol", [("h264", 3.0), ("ffv1", 0.0)])
def test_plain_videos_hold_every_row_at_the_trial_rate(tmp_path, trial, codec, tol):
    path, _ = trial
    paths = export_trial(path, "video", tmp_path / "v", codec=codec)
    videos = [p for p in paths if p.name != "VIDEOS.txt"]
    assert [p.name for p in videos] == [f"m1_t1_cam{i}{'.mp4' if codec == 'h264' else '.mkv'}" for i in range(1, 5)]
    for c, p in enumerate(videos):
        frames, fps = read_video(p)                       # OpenCV, as DLC and SLEAP read videos
        assert len(frames) == N and fps == pytest.approx(250.0, abs=0.01)
        for f in (0, 7, N - 1):
            if (c, f) == (3, 20):
                continue
            err = np.abs(frames[f].astype(int) - synth.frame_rgb(c, f)).mean()
            assert err <= tol, (p.name, f, err)
    frames, _ = read_video(videos[3])
    assert frames[20].max() <= 2                       # the missing frame is black, later frames keep their rows
    assert np.abs(frames[21].astype(int) - synth.frame_rgb(3, 21)).mean() <= tol


def test_dlc_h5_is_found_beside_the_videos_and_reads_with_pandas(tmp_path, trial):
    path, run = trial
    out = tmp_path / "dlc"
    videos = [p for p in export_trial(path, "video", out) if p.suffix == ".mp4"]
    written = export_trial(path, "dlc", out)
    scorer = "DLC_labrig_full"
    h5 = [p for p in written if p.suffix == ".h5"]
    assert len(h5) == 4
    for c, video in enumerate(videos):
        # DeepLabCut's find_analyzed_data: an .h5 in the folder whose name starts with
        # <video stem><scorer>, not filtered, no skeleton/_sk/_bx/_el tracker suffix
        found = [f for f in os.listdir(out) if f.endswith(".h5") and f.startswith(video.stem + scorer)
                 and "filtered" not in f and "skeleton" not in f
                 and not Path(f).stem.endswith(("_sk", "_bx", "_el"))]
        assert found == [f"{video.stem}{scorer}.h5"]
        df = pd.read_hdf(out / found[0], HDF_KEY)      # as DLC and anipose read it
        assert df.columns.names == ["scorer", "bodyparts", "coords"]
        assert list(df.columns.get_level_values("bodyparts").unique()) == list(PAWS)
        assert len(df) == N
        for p, paw in enumerate(PAWS):
            np.testing.assert_allclose(df[scorer][paw]["x"].to_numpy(), run.xy[:, c, p, 0], atol=1e-4)
    df = pd.read_hdf(h5[2], HDF_KEY)
    assert np.isnan(df[scorer]["front_left"]["x"][11]) and df[scorer]["front_left"]["likelihood"][11] == 0.0
    assert df[scorer]["front_left"]["likelihood"][0] == LIKELIHOOD["detected"]


def test_sleap_project_reads_back_with_sleap_io(tmp_path, trial):
    path, run = trial
    out = tmp_path / "sl"
    written = export_trial(path, "sleap", out)
    slp = out / "m1_t1.slp"
    assert slp in written
    moved = tmp_path / "moved"
    out.rename(moved)                                  # the folder moves as a whole: videos are linked by name
    labels = sio.load_slp(str(moved / "m1_t1.slp"))
    assert [n.name for n in labels.skeletons[0].nodes] == list(PAWS)
    assert [Path(v.filename).name for v in labels.videos] == [f"m1_t1_cam{i}.mp4" for i in range(1, 5)]
    assert all(v.exists() for v in labels.videos)
    assert labels.videos[0].shape == (N, synth.H, synth.W, 3)
    assert len(labels.labeled_frames) == 4 * N - 1     # cam4 frame 20 is a missing frame: no instance
    for lf in labels.labeled_frames:
        c = labels.videos.index(lf.video)
        assert len(lf.instances) == 1 and lf.instances[0].track.name == "mouse"
        np.testing.assert_allclose(lf.instances[0].numpy(), run.xy[lf.frame_idx, c], atol=1e-4)
    lf = next(x for x in labels.labeled_frames if x.video is labels.videos[2] and x.frame_idx == 11)
    assert np.isnan(lf.instances[0].numpy()[2]).all()  # front_left lost in cam3 at frame 11


def test_nwb_reads_back_with_pynwb_and_passes_nwbinspector(tmp_path, trial):
    path, run = trial
    out = tmp_path / "nwb"
    written = export_trial(path, "nwb", out, nwb={"age": "P90D", "sex": "F", "institution": "Test lab institute",
                                                  "experimenter": "Doe, Jane"})
    nwb_path = out / "m1_t1.nwb"
    assert nwb_path in written
    with pynwb.NWBHDF5IO(str(nwb_path), "r") as io:
        nwb = io.read()
        assert nwb.subject.subject_id == "m1" and nwb.subject.age == "P90D"
        assert nwb.session_id == "s1"
        beh = nwb.processing["behavior"]
        assert list(beh["Skeletons"].skeletons["paws"].nodes[:]) == list(PAWS)
        for c in range(4):
            pe = beh[f"pose_cam{c + 1}"]
            assert pe.device.name == f"cam{c + 1}"
            assert list(pe.source_video.external_file[:]) == [f"m1_t1_cam{c + 1}.mp4"]
            for p, paw in enumerate(PAWS):
                np.testing.assert_allclose(pe.pose_estimation_series[paw].data[:], run.xy[:, c, p], atol=1e-4)
        s = beh["pose_cam1"].pose_estimation_series["front_right"]
        # frame times from the clock model: pulse k at GAIN * k after the first pulse (~0.5 s after the start)
        with open_trial(path) as r:
            t0 = r.clock_fit["offset"] - _dt.datetime.fromisoformat(r.meta.start_time).timestamp()
        assert 0.4 < t0 < 0.6
        assert s.starting_time == pytest.approx(t0, abs=1e-6) and s.rate == pytest.approx(1 / GAIN, rel=1e-12)
        np.testing.assert_allclose(s.get_timestamps(), t0 + GAIN * np.arange(N), atol=1e-6)
        p3 = beh["pose_3d"]
        np.testing.assert_allclose(p3.pose_estimation_series["hind_left"].data[:], run.xyz[:, 3], atol=1e-4)
        assert '"method": "full"' in p3.description
        cam = nwb.devices["cam2"]
        with open_trial(path) as r:
            L = r.calibration.coefs[1]
        from labrig.geometry.dlt import camera_matrix_from_dlt
        P = cam.intrinsic_matrix[:] @ np.hstack([cam.rotation_matrix[:], cam.translation_vector[:][:, None]])
        P0 = camera_matrix_from_dlt(L)
        np.testing.assert_allclose(P / P[2, 3], P0 / P0[2, 3], rtol=1e-6, atol=1e-9)
        video = nwb.acquisition["video_cam1"]
        assert list(video.external_file[:]) == ["m1_t1_cam1.mp4"] and (out / "m1_t1_cam1.mp4").is_file()
    messages = list(nwbinspector.inspect_nwbfile(nwbfile_path=str(nwb_path)))
    bad = [m for m in messages if m.importance.name not in ("BEST_PRACTICE_SUGGESTION",)]
    assert not bad, "\n".join(f"{m.importance.name} {m.check_function_name}: {m.message}" for m in bad)


def test_nwb_without_a_clock_model_uses_the_rate_and_says_so(tmp_path):
    path = synth.make_trial(tmp_path / "t.h5", n_frames=10)
    write_tracking_run(path, synth.tracking_run(10))
    export_trial(path, "nwb", tmp_path / "o", nwb={"age": "P90D"})
    with pynwb.NWBHDF5IO(str(tmp_path / "o" / "t.nwb"), "r") as io:
        s = io.read().processing["behavior"]["pose_cam1"].pose_estimation_series["front_right"]
        np.testing.assert_allclose(s.get_timestamps(), np.arange(10) / synth.RATE, atol=1e-12)
        assert "no triggerbox clock model" in s.description


def test_anipose_reads_the_calibration_and_the_dlc_tables(tmp_path, trial):
    # aniposelib pins opencv-contrib-python (it clashes with labrig's headless OpenCV) and its
    # triangulation needs jax, so it is not a labrig[test] dependency: `pip install --no-deps
    # aniposelib toml` makes this test run. aniposelib's own projection (cv2.projectPoints through
    # its CameraGroup) of labrig's 3D must land on the DLC tables' 2D exactly as labrig's DLT
    # reprojection does (the per-camera reprojection errors stored in the run).
    if os.environ.get("LABRIG_REQUIRE_TOOLS") == "1":
        import aniposelib  # noqa: F401 - CI installs it (.ci/run): missing there is a failure, not a skip
    else:
        pytest.importorskip("aniposelib", reason="pip install --no-deps aniposelib toml")
    from aniposelib.cameras import CameraGroup

    from labrig.calibrate.anipose import write_anipose_toml
    path, run = trial
    out = tmp_path / "ani"
    export_trial(path, "dlc", out)
    with open_trial(path) as r:
        write_anipose_toml(out / "calibration.toml", r.calibration)
    cgroup = CameraGroup.load(str(out / "calibration.toml"))
    assert cgroup.get_names() == ["cam1", "cam2", "cam3", "cam4"]
    xyz = run.xyz.astype(np.float64)
    ok = np.isfinite(xyz[..., 0])
    proj = cgroup.project(xyz[ok]).reshape(4, -1, 2)                              # (C, n, 2)
    for c in range(4):
        df = pd.read_hdf(out / f"m1_t1_cam{c + 1}DLC_labrig_full.h5", HDF_KEY)     # as anipose loads them
        scorer = df.columns.get_level_values(0)[0]
        xy = np.stack([df[scorer][paw][["x", "y"]].to_numpy() for paw in PAWS], axis=1)[ok]   # (n, 2)
        err = np.linalg.norm(proj[c] - xy, axis=-1)
        have = np.isfinite(err)
        assert have.sum() > 0.8 * len(err)
        np.testing.assert_allclose(err[have], run.reproj[..., c][ok][have], atol=1e-3)
