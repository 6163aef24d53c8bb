"""`labrig record` end to end on the simulated rig (tiny frames so it is fast)."""
import numpy as np

from labrig.acquire import rig as rig_mod
from labrig.cli import main
from labrig.store.trial import open_trial

from .helpers import TinySource, frame_values, value

TOML = """
rig_name = "rigA"
data_dir = "data"
[triggerbox]
port = "sim"
rate_hz = 250.0
[[cameras]]
name = "left1"
side = "left"
roi = { offset_x = 0, offset_y = 0, width = 64, height = 48 }
[[cameras]]
name = "left2"
side = "left"
roi = { offset_x = 0, offset_y = 0, width = 64, height = 48 }
"""


def test_record_command(tmp_path, monkeypatch, capsys):
    (tmp_path / "rig.toml").write_text(TOML)
    monkeypatch.setattr(rig_mod, "_sim_source", lambda *a, **k: TinySource())
    rc = main(["record", "--config", str(tmp_path / "rig.toml"), "--subject", "m7", "--session", "2024-05-01",
               "--trial", "t3", "--frames", "40", "--raw"])
    out, err = capsys.readouterr()
    assert rc == 0, out + err
    assert "trial complete" in out and "left1: 40/40 frames" in out and "left2: 40/40 frames" in out
    assert "capture  [" in err and "save     [" in err
    path = tmp_path / "data" / "m7" / "2024-05-01" / "rigA-t3.h5"
    with open_trial(path) as r:
        assert r.complete and [c.name for c in r.cameras] == ["left1", "left2"]
        assert np.array_equal(frame_values(r, 1), [value(1, k) for k in range(40)])
        assert r.raw(0, 5)[0, 0] == value(0, 5)
    # the same trial again is refused, not overwritten
    rc = main(["record", "--config", str(tmp_path / "rig.toml"), "--subject", "m7", "--session", "2024-05-01",
               "--trial", "t3", "--frames", "40"])
    assert rc == 2 and "already exists" in capsys.readouterr().err


def test_record_rejects_bad_names(tmp_path, monkeypatch, capsys):
    (tmp_path / "rig.toml").write_text(TOML)
    monkeypatch.setattr(rig_mod, "_sim_source", lambda *a, **k: TinySource())
    rc = main(["record", "--config", str(tmp_path / "rig.toml"), "--subject", "../etc", "--trial", "t", "--frames", "5"])
    assert rc == 2 and "subject" in capsys.readouterr().err
