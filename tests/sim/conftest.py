"""Shared simulated rigs for the sim tests (built once per session: views cost ~0.3-1 s per camera)."""
from __future__ import annotations

import pytest

from labrig.sim.rig import SimRig


@pytest.fixture(scope="session")
def rig() -> SimRig:
    return SimRig(seed=0, n_frames=1000)


@pytest.fixture(scope="session")
def quiet_rig() -> SimRig:
    """Same scene, no sensor noise (so the mosaic can be compared exactly)."""
    return SimRig(seed=0, n_frames=1000, noise=0.0)
