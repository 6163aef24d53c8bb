"""Old import paths of modules that moved, kept for one release.

labrig 0.2 gave the flat top level packages (docs/architecture.md, "Module
map"). Code written against the old paths keeps working: importing an old
name returns the module at its new place (the same module object, so
``monkeypatch.setattr`` on either name patches both). New code imports the
new path; this table goes in the release after next.

The old files are not left behind as re-export stubs on purpose: a moved file
whose old path is deleted is a rename to git, so branches that edited the old
file merge onto the new one.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from types import ModuleType

# old dotted path -> new dotted path (moved to X; kept for one release)
MOVED: dict[str, str] = {
    "labrig.trial": "labrig.store.trial",
    "labrig.trial_layout": "labrig.store.layout",
    "labrig.trial_read": "labrig.store.reader",
    "labrig.tracks": "labrig.store.tracks",
    "labrig.catalogue": "labrig.store.catalogue",
    "labrig.importer": "labrig.store.importer",
    "labrig.batch": "labrig.track.batch",
    "labrig.batch_args": "labrig.track.batch_args",
    "labrig.evaluate": "labrig.track.evaluate",
    "labrig.acquire.debayer": "labrig.bayer",
    "labrig.calibrate.dlt": "labrig.geometry.dlt",
    "labrig.calibrate.model": "labrig.geometry.calibration",
    "labrig.calibrate.fit": "labrig.geometry.fit",
}


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, target: str) -> None:
        self.target = target
        self.target_spec: importlib.machinery.ModuleSpec | None = None

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        module = importlib.import_module(self.target)
        self.target_spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        # the import system stamped the alias's spec on the shared module: give it back its own
        module.__spec__ = self.target_spec


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Resolves the old path of a moved module to the module at its new path."""

    def find_spec(self, fullname: str, path: object = None, target: object = None
                  ) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.util.spec_from_loader(fullname, _AliasLoader(new))


def install() -> None:
    """Put the finder first on sys.meta_path (once per interpreter)."""
    if not any(isinstance(f, MovedModuleFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, MovedModuleFinder())
