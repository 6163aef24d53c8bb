"""The import contracts of pyproject.toml hold (lint-imports), and they do catch a back edge."""
import os
import shutil
import subprocess
from pathlib import Path

from tests.conftest import need_tools

ROOT = Path(__file__).resolve().parents[2]


def _lint(pythonpath: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    return subprocess.run(["lint-imports", "--config", str(ROOT / "pyproject.toml"), "--no-cache"],
                          capture_output=True, text=True, env=env, cwd=pythonpath)


def test_import_contracts_hold():
    need_tools("lint-imports")
    p = _lint(ROOT)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "0 broken" in p.stdout


def test_a_core_module_importing_the_simulator_breaks_the_contracts(tmp_path):
    """Same contracts on a copy of labrig where the trial reader imports the simulator."""
    need_tools("lint-imports")
    shutil.copytree(ROOT / "labrig", tmp_path / "labrig", ignore=shutil.ignore_patterns("__pycache__", "data"))
    reader = tmp_path / "labrig" / "store" / "reader.py"
    reader.write_text(reader.read_text() + "\nimport labrig.sim.rig  # a back edge\n")
    p = _lint(tmp_path)
    assert p.returncode != 0
    assert "labrig.store.reader -> labrig.sim.rig" in p.stdout
