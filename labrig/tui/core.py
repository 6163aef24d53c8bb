"""The one place the terminal UI reaches into labrig's core, and says what is missing.

The TUI asks, the core does: every screen gets its work done by the
functions named here (they live in labrig.acquire, labrig.calibrate,
labrig.track, labrig.sim ...). A core function that this labrig build
does not provide yet raises :class:`CoreMissingError`, whose text the
screen shows in place of the feature, so nothing is faked.
"""
from __future__ import annotations

import importlib

from labrig.errors import LabrigError


class CoreMissingError(LabrigError):
    """A core function the terminal UI needs is not part of this labrig build."""


def core(module: str | tuple[str, ...], name: str, what: str):
    """The attribute ``name`` of the first of ``module`` that has it, or CoreMissingError."""
    modules = (module,) if isinstance(module, str) else tuple(module)
    for mod_name in modules:
        try:
            mod = importlib.import_module(mod_name)
        except ModuleNotFoundError as exc:
            if exc.name and mod_name.startswith(exc.name):
                continue
            raise
        if hasattr(mod, name):
            return getattr(mod, name)
    raise CoreMissingError(f"{what} needs {modules[0]}.{name}, which this labrig does not have yet")


def missing(module: str | tuple[str, ...], name: str, what: str) -> str:
    """'' when the core function exists, else the message saying what is missing."""
    try:
        core(module, name, what)
    except CoreMissingError as exc:
        return str(exc)
    return ""
