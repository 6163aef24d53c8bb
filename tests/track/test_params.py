"""TrackParams: the rig.toml [tracking] section maps onto the tracker's parameter names."""
import pytest

from labrig.config import TrackingParams
from labrig.errors import TrackingError
from labrig.track.params import TrackParams


def test_from_config_maps_every_field():
    cfg = TrackingParams(num_slic=9000, collision_threshold=45.0, start_frame_collision=30, paw_x_window=60,
                         paw_y_window=35, weights_front=[1, 0, 4, 2, 2, 0, 1, 4],
                         weights_hind=[2, 0, 3, 1, 2, 0, 2, 4])
    p = TrackParams.from_config(cfg)
    assert (p.num_slic, p.collision_threshold, p.start_frame_collision) == (9000, 45.0, 30)
    assert (p.window_x, p.window_y) == (60, 35)
    assert p.weights_front == (1, 0, 4, 2, 2, 0, 1, 4) and p.weights_hind == (2, 0, 3, 1, 2, 0, 2, 4)
    assert p.gate_mm == TrackParams().gate_mm          # not in the config: tracker default


def test_from_config_defaults_and_overrides():
    p = TrackParams.from_config(TrackingParams(), superpixels="skimage")
    assert p.superpixels == "skimage" and p.window_x == 70 and p.collision_threshold == 50.0
    assert TrackParams.from_config({"paw_x_window": 50}).window_x == 50


def test_from_config_rejects_bad_input():
    with pytest.raises(TrackingError, match="not a tracking configuration"):
        TrackParams.from_config(object())
    with pytest.raises(TrackingError, match="window_x"):
        TrackParams.from_config({"paw_x_window": 0})
    with pytest.raises(TrackingError, match="unknown tracking parameters"):
        TrackParams.from_config({}, nonsense=1)
