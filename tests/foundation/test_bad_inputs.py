"""A table of bad inputs fed to the whole CLI (issue 14): each gives a clear one-line error or an
explicit warning, never a Python traceback, and nothing is accepted silently."""
import dataclasses
import os
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

from labrig.cli import main
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, write_tracking_run
from tests.export import synth

LEGO = Path(__file__).resolve().parents[2] / "labrig" / "data" / "lego_object.csv"

GOOD_TOML = '''rig_name = "r"
{top}
[triggerbox]
port = "sim"
rate_hz = 250.0
[[cameras]]
name = "cam1"
roi = {{ offset_x = {ox}, offset_y = 0, width = 128, height = 96 }}
{cam}
'''


def _toml(tmp, top="", ox=0, cam=""):
    if "data_dir" not in top:
        top = 'data_dir = "data"\n' + top
    p = tmp / "rig.toml"
    p.write_text(GOOD_TOML.format(top=top, ox=ox, cam=cam))
    return str(p)


def _trial(tmp, name="t1", **meta):
    p = tmp / f"{name}.h5"
    w = TrialWriter.create(p, cameras=[CameraSpec("cam1", 64, 64, bayer=None)], n_frames=3, rate_hz=250,
                           meta=TrialMeta("m", "s", name, "r", **meta))
    for k in range(3):
        w.write_frame(0, k, rgb=np.full((64, 64, 3), 50, np.uint8), pulse=k)
    return str(w.close())


def _corrupt_summary(tmp):
    p = _trial(tmp)
    with h5py.File(p, "r+") as f:
        f["summary"].attrs["summary_json"] = "{broken"
    return p


def _damaged_attribute(tmp):
    """A variable-length string attribute whose global heap is overwritten: reading it fails in HDF5."""
    p = _trial(tmp)
    data = bytearray(Path(p).read_bytes())
    i = data.find(b"GCOL")
    while i >= 0:
        data[i:i + 4] = b"XXXX"
        i = data.find(b"GCOL", i + 4)
    Path(p).write_bytes(bytes(data))
    return p


def _n_frames_past_datasets(tmp):
    p = _trial(tmp)
    with h5py.File(p, "r+") as f:
        f.attrs["n_frames"] = 50
    return p


def _run_without_xyz(tmp):
    p = synth.make_trial(tmp / "x.h5")
    run = synth.tracking_run(30)
    run = dataclasses.replace(run, xyz=np.full_like(run.xyz, np.nan))
    write_tracking_run(p, run)
    return str(p)


def _binary(tmp, name):
    p = tmp / name
    p.write_bytes(bytes(range(256)) * 4)
    return str(p)


def _ro_dir(tmp):
    d = tmp / "ro"
    d.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(d)], capture_output=True)
    if r.returncode:
        os.chmod(d, 0o555)     # (root ignores this; the mount is the real test)
    return str(d)


def _init_conflict(tmp):
    p = tmp / "init.csv"
    p.write_text("camera,paw,frame,x,y\ncam1,front_right,0,10,10\ncam1,front_right,0,40,40\n")
    return str(p)


# (id, argv builder (tmp -> list[str]), what the message must name)
CASES = [
    ("config-check-data-dir-under-a-file", lambda t: ["config", "check", _toml(t, 'data_dir = "/etc/passwd/x"')],
     "not a directory"),
    ("record-data-dir-under-a-file", lambda t: ["record", "-c", _toml(t, 'data_dir = "/etc/passwd/x"'),
                                                "-s", "m", "-t", "t1", "-n", "3", "--prerender", "2"], "passwd"),
    ("record-rate-1", lambda t: ["record", "-s", "m", "-t", "t", "--rate", "1", "--data-dir", str(t)], "rate_hz"),
    ("record-prerender-0", lambda t: ["record", "-s", "m", "-t", "t", "--prerender", "0", "--data-dir", str(t)],
     "--prerender"),
    ("record-read-only-data-dir", lambda t: ["record", "-c", _toml(t), "-s", "m", "-t", "t", "-n", "3",
                                             "--prerender", "2", "--data-dir", _ro_dir(t)], "ro"),
    ("calibrate-binary-points", lambda t: ["calibrate", "--object", str(LEGO), "--image", f"cam1={_binary(t, 'i.png')}",
                                            "--points", _binary(t, "pts.csv"), "--no-detect", "-o", str(t / "cal")],
     "pts.csv"),
    ("track-binary-init", lambda t: ["track", _trial(t), "--init", _binary(t, "init.csv")], "init.csv"),
    ("track-conflicting-init-rows", lambda t: ["track", _trial(t), "--init", _init_conflict(t)], "front_right"),
    ("info-corrupt-summary-json", lambda t: ["info", _corrupt_summary(t)], "damaged"),
    ("info-damaged-attribute", lambda t: ["info", _damaged_attribute(t)], "damaged"),
    ("ls-damaged-attribute", lambda t: ["ls", str(Path(_damaged_attribute(t)).parent)], "damaged"),
    ("info-n-frames-past-datasets", lambda t: ["info", _n_frames_past_datasets(t)], "n_frames is 50"),
    ("track-n-frames-past-datasets", lambda t: ["track", _n_frames_past_datasets(t), "--init", "x.csv"],
     "n_frames is 50"),
    ("export-dltdv-without-xyz", lambda t: ["export", _run_without_xyz(t), "--format", "dltdv", "-o",
                                            str(t / "o")], "xyz"),
    ("export-gait-without-xyz", lambda t: ["export", _run_without_xyz(t), "--format", "gait", "-o",
                                           str(t / "o")], "xyz"),
    ("config-missing-calibration-dir", lambda t: ["config", "check", _toml(t, 'calibration = "nope"')], "nope"),
    ("config-roi-off-sensor", lambda t: ["config", "check", _toml(t, ox=3000)], "sensor"),
    ("config-store-raw-yes", lambda t: ["config", "check", _toml(t, 'store_raw = "yes"')], "store_raw"),
    ("record-empty-session", lambda t: ["record", "-s", "m", "-t", "t", "--session", "", "--data-dir", str(t)],
     "--session"),
    ("record-trial-name-x-dot", lambda t: ["record", "-c", _toml(t), "-s", "m", "-t", "x.", "-n", "3",
                                           "--prerender", "2"], "'x.'"),
    ("record-operator-escape-code", lambda t: ["record", "-s", "m", "-t", "t", "--operator", "a\x1b[2Jb",
                                               "--data-dir", str(t)], "control characters"),
    ("config-operator-escape-code", lambda t: ["config", "check", _toml(t, 'operator = "a\\u001b[2Jb"')],
     "control characters"),
    ("export-existing-output", lambda t: ["export", str(synth_tracked(t)), "--format", "tidy", "-o",
                                          str(existing_dir(t))], "--force"),
]


def synth_tracked(t):
    p = synth.make_trial(t / "tr.h5")
    write_tracking_run(p, synth.tracking_run(30))
    return p


def existing_dir(t):
    d = t / "out"
    d.mkdir(exist_ok=True)
    (d / "tr_run_001_tidy.csv").write_text("keep me")
    (d / "keep.txt").write_text("keep me")
    return d


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_gives_a_clear_error_not_a_traceback(tmp_path, capsys, case):
    _, argv, names = case
    os.chdir(tmp_path)
    args = argv(tmp_path)
    try:
        rc = main(args)
    except SystemExit as exc:       # argparse's own usage error: one line, exit 2
        rc = exc.code
    out = capsys.readouterr()
    text = out.out + out.err
    assert "Traceback" not in text
    if rc == 0:     # accepted: only with an explicit warning or a reported damage
        assert "warning" in text.lower() or "damaged" in text.lower(), text
    else:
        err_lines = [ln for ln in out.err.splitlines() if ln.startswith("labrig")]
        assert err_lines, text
    assert names in text, text
    subprocess.run(["umount", "-l", str(tmp_path / "ro")], capture_output=True)


def test_info_escapes_terminal_codes_in_names(tmp_path, capsys):
    p = _trial(tmp_path, operator="x\x1b[31mred", note="n\x07")
    assert main(["info", p]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out and "\\x1b[31mred" in out
