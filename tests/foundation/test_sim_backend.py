"""The simulator is injected, not imported by the core: open_rig needs the scene for sim cameras."""
import pytest

from labrig.acquire.rig import open_rig
from labrig.config import default_config
from labrig.errors import ConfigError
from labrig.sim.backend import needs_scene, scene_for_config


def test_open_rig_without_a_scene_for_sim_cameras_names_the_fix():
    cfg = default_config()
    assert needs_scene(cfg)
    with pytest.raises(ConfigError, match="sim_source=labrig.sim.backend.scene_for_config"):
        open_rig(cfg)


def test_scene_for_config_covers_every_roi():
    cfg = default_config()
    scene = scene_for_config(cfg, scene_frames=2)
    assert scene.width >= max(c.roi.offset_x + c.roi.width for c in cfg.cameras)
    assert scene.height >= max(c.roi.offset_y + c.roi.height for c in cfg.cameras)
    no_sim = cfg.model_copy(update={"cameras": []})
    assert not needs_scene(no_sim)
    with pytest.raises(ConfigError, match="no simulated cameras"):
        scene_for_config(no_sim)
