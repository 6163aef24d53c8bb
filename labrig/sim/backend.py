"""The simulator as a camera backend: the scene that `backend = "sim"` cameras film.

The core does not import labrig.sim (an import contract in pyproject.toml
says so): ``labrig.acquire.rig.open_rig`` takes the scene as *sim_source*,
and the composition roots (``labrig record``, the TUI, the demo, the
benchmarks) build it here from the rig config and pass it in.
"""
from __future__ import annotations

from labrig.config import RigConfig
from labrig.errors import ConfigError
from labrig.sim.rig import SimRig


def needs_scene(config: RigConfig) -> bool:
    """True when *config* has simulated cameras (which film a simulated scene)."""
    return any(c.backend == "sim" for c in config.cameras)


def scene_for_config(config: RigConfig, *, seed: int = 0, scene_frames: int = 1000) -> SimRig:
    """The simulated rig the config's sim cameras film: one Bayer pattern, big enough for every ROI."""
    sim_cams = [c for c in config.cameras if c.backend == "sim"]
    if not sim_cams:
        raise ConfigError("the rig config has no simulated cameras (backend = \"sim\")")
    bayers = {c.bayer for c in sim_cams}
    if len(bayers) > 1:
        raise ConfigError(f"simulated cameras must share one Bayer pattern, got {sorted(bayers)}")
    width = max(c.roi.offset_x + c.roi.width for c in sim_cams)
    height = max(c.roi.offset_y + c.roi.height for c in sim_cams)
    return SimRig(seed=seed, n_frames=scene_frames, rate_hz=config.triggerbox.rate_hz, bayer=bayers.pop(),
                  width=width, height=height)
