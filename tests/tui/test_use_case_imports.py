"""The TUI reaches labrig's core only through use-case modules (and the foundation and the trial store).

Every ``import`` of labrig.tui, at any depth of the file, is checked: a screen that calls the tracker,
the recorder or a device directly fails here (the import-linter contract in pyproject.toml says the
same for the modules that exist; this test also covers modules added later).
"""
from __future__ import annotations

import ast
from pathlib import Path

import labrig.tui

ALLOWED = ("labrig.tui", "labrig.config", "labrig.conventions", "labrig.errors", "labrig.store",
           "labrig.acquire.service", "labrig.track.service", "labrig.calibrate.service", "labrig.export.service",
           "labrig.doctor",            # the doctor is itself a use case (the checks of `labrig doctor`)
           "labrig.service")           # the lab service's store status (queued, running, done)
# the `labrig tui` entry point injects the simulated scene into open_rig, as `labrig record` does
ENTRY_POINT = {"tui/commands.py": ("labrig.acquire.rig", "labrig.sim.backend")}


def _imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module in ("labrig.acquire", "labrig.track", "labrig.calibrate", "labrig.export"):
                yield from (f"{node.module}.{a.name}" for a in node.names)
            else:
                yield node.module


def test_the_tui_imports_only_use_cases_foundation_and_store():
    root = Path(labrig.tui.__file__).parent
    bad = []
    for path in sorted(root.rglob("*.py")):
        for name in _imports(path):
            if name == "labrig" or name.startswith("labrig."):
                if name in ENTRY_POINT.get(str(path.relative_to(root.parent)), ()):
                    continue
                if not any(name == a or name.startswith(a + ".") for a in ALLOWED):
                    bad.append(f"{path.relative_to(root.parent)}: {name}")
    assert not bad, "labrig.tui imports core modules directly:\n" + "\n".join(bad)


def test_there_is_no_string_lookup_of_core_functions():
    root = Path(labrig.tui.__file__).parent
    assert not (root / "core.py").exists() and not (root / "rigstate.py").exists()
    assert not [p for p in root.rglob("*.py") if "importlib" in p.read_text()]
