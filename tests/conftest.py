"""Shared test setup.

Tests that need an installed tool (simavr + avr-gcc, tmux, h5dump) use the
``require_tool`` fixture or ``tool_available()``: locally a missing tool skips
the test; in CI (``LABRIG_REQUIRE_TOOLS=1``, set by .ci/run) it FAILS, so a
missing install step can never pass as a skip.
"""
from __future__ import annotations

import os
import shutil

import pytest


def pytest_addoption(parser):
    parser.addoption("--triggerbox-port", default=None,
                     help="also run the triggerbox behaviour suite against real hardware on this serial port")
    parser.addoption("--ximea", action="store_true", default=False,
                     help="also run the camera tests against real Ximea cameras (needs xiapipy + driver)")


def tools_required() -> bool:
    return os.environ.get("LABRIG_REQUIRE_TOOLS", "") == "1"


def need_tools(*names: str) -> None:
    """Skip (locally) or fail (CI) unless every named executable is on PATH."""
    missing = [n for n in names if shutil.which(n) is None]
    if missing:
        msg = f"required tool(s) not installed: {', '.join(missing)}"
        if tools_required():
            pytest.fail(msg + " (LABRIG_REQUIRE_TOOLS=1: .ci/run must install them)")
        pytest.skip(msg)


@pytest.fixture
def require_tool():
    return need_tools
