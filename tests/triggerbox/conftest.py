"""Fixtures of the triggerbox behaviour suite: one ``backend`` fixture, parametrised over
the Python emulator, the real firmware in simavr, and real hardware (``--triggerbox-port``)."""
from __future__ import annotations

import pytest

from tests.conftest import need_tools
from tests.triggerbox.backends import HardwareBackend, PythonBackend, SimavrBackend


@pytest.fixture(scope="session")
def simavr_build():
    """Build firmware + harness once per session (make: no-ops when up to date)."""
    need_tools("avr-gcc", "avr-objcopy", "simavr", "gcc", "make")
    from labrig.triggerbox.simavr import build
    return build()


def make_backend(request, kind: str, **kw):
    if kind == "python":
        return PythonBackend(**kw)
    if kind == "python-strawlab":              # the emulator's model of an unmodified Straw Lab v14 box
        return PythonBackend(flavor="strawlab", **{"boot_delay": 0.0, **kw})
    if kind == "simavr":
        elf, harness = request.getfixturevalue("simavr_build")
        return SimavrBackend(elf, harness, **kw)
    port = request.config.getoption("--triggerbox-port")
    if not port:
        pytest.skip("real hardware: give --triggerbox-port /dev/ttyACM0")
    return HardwareBackend(port, **kw)


@pytest.fixture(params=["python", "simavr", "hardware"])
def backend(request):
    b = make_backend(request, request.param)
    yield b
    b.close()


@pytest.fixture
def backend_factory(request):
    """Make a backend of the current parametrised kind with extra options (e.g. realtime=True)."""
    made = []

    def factory(kind: str, **kw):
        b = make_backend(request, kind, **kw)
        made.append(b)
        return b
    yield factory
    for b in made:
        b.close()
