"""The batch with the real tracker (labrig.track.pipeline.track_trial) on a tiny synthetic trial."""
from __future__ import annotations

import numpy as np

from labrig.track import batch
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, read_tracking_run


def test_batch_calls_the_real_tracker(tmp_path):
    from tests.track.synth import SynthRig
    rig = SynthRig(n_frames=8)
    path = tmp_path / "s1" / "sim-t1.h5"
    cams = [CameraSpec(n, *rig.size, bayer=None, side=s) for n, s in zip(rig.camera_names, rig.sides)]
    w = TrialWriter.create(path, cameras=cams, n_frames=rig.n_frames, rate_hz=250.0,
                           meta=TrialMeta(subject="m", session="s1", trial="t1", rig="sim"),
                           calibration=rig.calibration, check_disk=False)
    for f in range(rig.n_frames):
        for c in range(4):
            w.write_frame(c, f, rgb=rig.render_rgb(c, f))
    w.close()
    path.with_name("sim-t1.init.csv").write_text(rig.init_csv())
    rep = batch.track_session(tmp_path, workers=1, options={"method": "slic3d"})
    assert rep.count("tracked") == 1, [r.message for r in rep.results]
    run = read_tracking_run(path)
    assert run.method == "slic3d" and run.n_frames == rig.n_frames
    own = np.zeros((4, 4), bool); own[:2, :2] = own[2:, 2:] = True
    err = np.linalg.norm(run.xy - rig.uv, axis=-1)[:, own]
    assert np.nanmedian(err) < 3.0
    from labrig.export import FORMATS, export_trial
    for fmt in FORMATS:                                  # every export reads the real tracker's run
        assert export_trial(path, fmt, tmp_path / "out")
    assert (tmp_path / "out" / "overlay_montage.avi").stat().st_size > 0


def test_labrig_track_on_a_session_directory(tmp_path):
    from labrig.cli import main
    from labrig.store.trial import list_tracking_runs
    from tests.track.synth import SynthRig
    rig = SynthRig(n_frames=6)
    paths = []
    for k in range(2):
        path = tmp_path / "s1" / f"sim-t{k}.h5"
        cams = [CameraSpec(n, *rig.size, bayer=None, side=s) for n, s in zip(rig.camera_names, rig.sides)]
        w = TrialWriter.create(path, cameras=cams, n_frames=rig.n_frames, rate_hz=250.0,
                               meta=TrialMeta(subject="m", session="s1", trial=f"t{k}", rig="sim"),
                               calibration=rig.calibration, check_disk=False)
        for f in range(rig.n_frames):
            for c in range(4):
                w.write_frame(c, f, rgb=rig.render_rgb(c, f))
        w.close()
        paths.append(path)
    (tmp_path / "s1" / "init.csv").write_text(rig.init_csv())          # one init for the session
    assert main(["track", str(tmp_path / "s1"), "--method", "slic3d", "--workers", "1"]) == 0
    assert all(list_tracking_runs(p) == ["run_001"] for p in paths)
    assert main(["track", str(tmp_path / "s1"), "--workers", "1"]) == 0   # resumable: nothing left to do
    assert all(list_tracking_runs(p) == ["run_001"] for p in paths)
    assert main(["track", str(tmp_path / "s1"), "--from-frame", "3"]) == 2
