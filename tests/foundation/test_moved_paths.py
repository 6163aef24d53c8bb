"""The old import paths of the modules moved in 0.2 still import, as the same module."""
import importlib
import subprocess
import sys

import pytest

from labrig._moved import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_path_is_the_new_module(old):
    code = (f"import importlib; old = importlib.import_module({old!r}); "
            f"new = importlib.import_module({MOVED[old]!r}); "
            f"assert old is new, (old, new); assert new.__spec__.name == {MOVED[old]!r}, new.__spec__")
    p = subprocess.run([sys.executable, "-W", "error", "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


def test_old_from_imports_keep_working():
    from labrig.calibrate.model import RigCalibration as Old
    from labrig.geometry.calibration import RigCalibration
    from labrig.trial import open_trial as old_open
    from labrig.store.trial import open_trial
    assert Old is RigCalibration and old_open is open_trial


def test_moved_files_are_gone_from_their_old_place():
    """No stub file at an old path: git sees each move as a rename."""
    for old in MOVED:
        assert importlib.util.find_spec(MOVED[old]).origin.endswith(MOVED[old].replace(".", "/") + ".py")
        spec = importlib.machinery.PathFinder.find_spec(old.rsplit(".", 1)[1],
                                                          importlib.import_module(old.rsplit(".", 1)[0]).__path__)
        assert spec is None, old
