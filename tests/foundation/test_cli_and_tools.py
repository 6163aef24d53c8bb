import subprocess
import sys

from labrig.cli import build_parser
from labrig.trial import CameraSpec, TrialMeta, TrialWriter
from tests.conftest import need_tools


def test_help_lists_every_command():
    p = subprocess.run([sys.executable, "-m", "labrig.cli", "--help"], capture_output=True, text=True)
    assert p.returncode == 0
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for cmd in ("config", "info", "ls", "import", "demo"):
        assert cmd in p.stdout and cmd in sub.choices


def test_config_init_and_check(tmp_path):
    p = tmp_path / "rig.toml"
    run = lambda *a: subprocess.run([sys.executable, "-m", "labrig.cli", *a], capture_output=True, text=True)
    assert run("config", "init", str(p)).returncode == 0
    assert run("config", "init", str(p)).returncode == 2          # never replaces without --force
    r = run("config", "check", str(p))
    assert r.returncode == 0 and "OK" in r.stdout
    p.write_text(p.read_text().replace("rate_hz = 250.0", "rate_hz = -5\nbogus = 1"))
    r = run("config", "check", str(p))
    assert r.returncode == 2 and "triggerbox.rate_hz" in r.stderr and "triggerbox.bogus: unknown key" in r.stderr


def test_trial_file_opens_in_h5dump(tmp_path):
    need_tools("h5dump")
    path = tmp_path / "t.h5"
    TrialWriter.create(path, cameras=[CameraSpec("cam1", 32, 16)], n_frames=3, rate_hz=250,
                       meta=TrialMeta("m", "s", "t", "r")).close()
    out = subprocess.run(["h5dump", "-H", str(path)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    for word in ('"schema"', '"image_origin"', "rgb", "missing", "host_time"):
        assert word in out.stdout
