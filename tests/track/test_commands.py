import numpy as np
import pytest

from labrig.cli import main
from labrig.track.templates import load_templates
from labrig.store.tracks import STATUS
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, list_tracking_runs, read_tracking_run

from .synth import SynthRig


@pytest.fixture(scope="module")
def trial(tmp_path_factory):
    rig = SynthRig(n_frames=30)
    d = tmp_path_factory.mktemp("trk")
    W, H = rig.size
    cams = [CameraSpec(n, W, H, bayer=None, side=s) for n, s in zip(rig.camera_names, rig.sides)]
    w = TrialWriter.create(d / "t.h5", cameras=cams, n_frames=rig.n_frames, rate_hz=250.0,
                           meta=TrialMeta("m1", "s1", "t1", "test"), calibration=rig.calibration,
                           check_disk=False)
    for f in range(rig.n_frames):
        for c in range(4):
            if (c, f) == (3, 12):
                w.mark_missing(c, f, pulse=f)            # one dropped frame in camera 4
            else:
                w.write_frame(c, f, rgb=rig.render_rgb(c, f), counter=f, cam_timestamp=f / 250, host_time=0.0,
                              pulse=f)
    path = w.close(complete=True)
    (d / "init.csv").write_text(rig.init_csv())
    return rig, str(path), str(d / "init.csv"), d


def test_track_cli_stores_runs_and_resumes(trial, capsys):
    rig, path, init, d = trial
    assert main(["track", path, "--init", init, "--method", "slic3d"]) == 0
    assert "stored run_001" in capsys.readouterr().out
    run = read_tracking_run(path)
    assert run.method == "slic3d"
    assert run.status[12, 3, 2] == STATUS["missing_frame"] and run.status[12, 2, 2] == STATUS["detected"]
    err = np.linalg.norm(run.xy - rig.uv, axis=-1)
    assert np.nanmax(err[:, :2, :2]) < 15
    assert main(["track", path, "--from-frame", "20", "--method", "slic3d"]) == 0
    assert list_tracking_runs(path) == ["run_001", "run_002"]
    again = read_tracking_run(path, "run_002")
    assert again.parent == "run_001" and np.array_equal(again.xy[:20], run.xy[:20], equal_nan=True)


def test_track_cli_errors_are_one_line(trial, capsys):
    rig, path, init, d = trial
    code = main(["track", path])                      # no --init: the automatic start, or the paws to click
    err = capsys.readouterr().err
    assert "automatic start" in err
    assert code == 0 or (code == 1 and "unsure of" in err and "--init" in err)   # the trial needs clicks
    # one init-file rule for the CLI, the lab worker and the TUI: the automatic start's paws go to
    # TRIAL.auto-init.csv, never to the user's TRIAL.init.csv
    from labrig.track.service import auto_init_path, init_path
    assert auto_init_path(path).exists() and not init_path(path).exists()
    bad = d / "bad.csv"; bad.write_text("camera,paw,frame,x,y\n1,front_right,0,9999,10\n")
    assert main(["track", path, "--init", str(bad)]) == 1   # a data error
    assert "outside" in capsys.readouterr().err
    assert main(["track", "template", path, "-o", str(d / "t.npz")]) == 1   # 30 frames: < 2 strides (data)


def test_default_templates_ship_and_are_periodic():
    t = load_templates()
    assert set(t) == {"front", "hind"}
    for bank in t.values():
        assert len(bank) >= 1
        for tpl in bank:
            su, sv = tpl.splines()
            assert su(0.0) == pytest.approx(su(1.0)) and np.ptp(tpl.u) > 10


def test_the_shipped_templates_are_remade_by_the_documented_command(tmp_path):
    out = tmp_path / "t.npz"
    assert main(["track", "template", "--sim", "--seed", "20", "-o", str(out)]) == 0
    made, shipped = load_templates(out), load_templates()
    for kind in ("front", "hind"):
        assert len(made[kind]) == len(shipped[kind]) == 1
        assert np.allclose(made[kind][0].u, shipped[kind][0].u) and np.allclose(made[kind][0].v, shipped[kind][0].v)


def test_template_command_builds_a_bank_by_stride_length(tmp_path, capsys):
    out = tmp_path / "bank.npz"
    assert main(["track", "template", "--sim", "--seed", "20", "21", "--bins", "3", "-o", str(out)]) == 0
    bank = load_templates(out)
    assert [len(bank["front"]), len(bank["hind"])] == [3, 3]
    periods = [t.period for t in bank["front"]]
    assert periods == sorted(periods) and periods[0] < periods[-1]     # short strides first
    assert "strides of" in capsys.readouterr().out
    assert main(["track", "template", "--sim", "--bins", "0", "-o", str(out)]) == 2


def test_track_cli_takes_the_rigs_tracking_parameters(trial, tmp_path):
    rig, path, init, d = trial
    cfg = tmp_path / "rig.toml"
    cfg.write_text("[tracking]\npaw_x_window = 55\npaw_y_window = 33\n")
    assert main(["track", path, "--init", init, "--method", "slic3d", "--config", str(cfg)]) == 0
    run = read_tracking_run(path)
    assert (run.params["window_x"], run.params["window_y"]) == (55, 33)
    assert main(["track", path, "--init", init, "--params", "[1, 2]"]) == 2
