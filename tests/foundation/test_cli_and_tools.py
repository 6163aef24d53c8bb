import subprocess
import sys

from labrig.cli import build_parser
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter
from tests.conftest import need_tools


def test_help_lists_every_command():
    p = subprocess.run([sys.executable, "-m", "labrig.cli", "--help"], capture_output=True, text=True)
    assert p.returncode == 0
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for cmd in ("config", "info", "ls", "import", "export", "demo", "sim", "triggerbox", "record",
                "calibrate", "track", "tui"):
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


def test_building_the_parser_imports_nothing_heavy():
    """Every `labrig` call builds the whole parser: the */commands.py modules and
    their packages must import OpenCV, numpy, scipy, pandas, h5py, textual only
    inside the command functions (1.8 s -> 0.2 s per invocation)."""
    heavy = ("cv2", "numpy", "scipy", "pandas", "h5py", "textual", "skimage", "pydantic")
    code = ("import sys, labrig.cli; labrig.cli.build_parser(); "
            f"print(','.join(m for m in {heavy!r} if m in sys.modules))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "", f"imported while building the parser: {p.stdout.strip()}"


def test_lazy_package_exports_still_resolve():
    import labrig.acquire as acquire
    import labrig.export as export
    from labrig.acquire.rig import open_rig
    from labrig.calibrate import commands, io
    from labrig.export.api import export_trial
    assert acquire.open_rig is open_rig and export.export_trial is export_trial
    assert set(acquire.__all__) <= set(dir(acquire)) | set(acquire._EXPORTS)
    assert commands.ORIGINS == io.ORIGINS


def test_ls_into_a_closed_pipe_is_not_a_traceback(tmp_path):
    long = "x" * 160                 # long names: > 64 KiB of table (more than a pipe buffers) from 300 rows
    for i in range(300):
        m = TrialMeta("m1", "s1", f"t{i}{long}", "r")
        TrialWriter.create(tmp_path / f"r-t{i}{long}.h5", cameras=[CameraSpec("cam1", 16, 16)], n_frames=1,
                           rate_hz=250, meta=m).close()
    p = subprocess.run(f"{sys.executable} -m labrig.cli ls {tmp_path} | head -1", shell=True,
                       capture_output=True, text=True)
    assert p.stdout.startswith("subject") and "Traceback" not in p.stderr, p.stderr
    full = subprocess.run([sys.executable, "-m", "labrig.cli", "ls", str(tmp_path)], capture_output=True,
                          text=True).stdout
    assert len(full.encode()) > 65536                           # the pipe really overflowed
