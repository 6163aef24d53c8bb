import tomllib

import pytest

from labrig.config import DEFAULT_TOML, default_config, load_config, parse_config
from labrig.errors import ConfigError


def test_default_toml_parses_to_the_paper_defaults():
    cfg = parse_config(tomllib.loads(DEFAULT_TOML))
    assert cfg.tracking.num_slic == 15000
    assert cfg.tracking.weights_front == [2, 0, 4, 2, 2, 0, 1, 4]
    assert cfg.tracking.weights_hind == [2, 0, 4, 1, 2, 0, 2, 4]
    assert (cfg.tracking.paw_x_window, cfg.tracking.paw_y_window) == (70, 40)
    assert [c.side for c in cfg.cameras] == ["right", "right", "left", "left"]
    assert cfg.is_simulated


def test_every_problem_is_reported_with_its_field(tmp_path):
    p = tmp_path / "rig.toml"
    p.write_text('rig_nam = "x"\n[triggerbox]\nrate_hz = "fast"\n'
                 '[[cameras]]\nname = "a"\nroi = { width = 3 }\nbayer = "RGBG"\n'
                 '[tracking]\nweights_front = [1, 2]\n')
    with pytest.raises(ConfigError) as e:
        load_config(p)
    msg = str(e.value)
    for field in ("rig_nam: unknown key", "triggerbox.rate_hz", "cameras.0.roi", "cameras.0.bayer",
                  "tracking.weights_front"):
        assert field in msg, msg


def test_malformed_toml_and_missing_file(tmp_path):
    p = tmp_path / "rig.toml"
    p.write_text("rig_name = \n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(p)
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "nope.toml")


def test_duplicate_cameras_rejected():
    with pytest.raises(ConfigError, match="duplicate camera name"):
        parse_config({"cameras": [{"name": "a"}, {"name": "a"}]})


def test_relative_paths_are_relative_to_the_file(tmp_path):
    p = tmp_path / "sub" / "rig.toml"
    p.parent.mkdir()
    p.write_text('data_dir = "data"\n')
    assert load_config(p).data_dir == tmp_path / "sub" / "data"
    assert load_config(None) == default_config()


def test_impossible_values_nan_and_exposure_longer_than_the_period(tmp_path):
    p = tmp_path / "rig.toml"
    p.write_text('[triggerbox]\nrate_hz = nan\n')
    with pytest.raises(ConfigError, match=r"triggerbox.rate_hz: Input should be a finite number"):
        load_config(p)
    p.write_text('[triggerbox]\nrate_hz = 250.0\n[[cameras]]\nname = "a"\nexposure_us = 5000\n')
    with pytest.raises(ConfigError, match=r"exposure of a \(5000 us\) is not shorter than the pulse period 4000 us"):
        load_config(p)
    p.write_text('[triggerbox]\nrate_hz = 100.0\n[[cameras]]\nname = "a"\nexposure_us = 5000\n')
    assert load_config(p).cameras[0].exposure_us == 5000


def test_default_toml_states_the_real_trial_layout():
    from labrig.store.trial import TrialMeta, trial_path
    assert "<subject>/<session>/<rig>-<trial>.h5" in DEFAULT_TOML
    assert trial_path("/d", TrialMeta("s", "x", "t", "r")).name == "r-t.h5"
