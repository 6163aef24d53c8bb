"""The paper's events occur in a 1000-frame trial and agree with the truth they come from."""
from __future__ import annotations

import numpy as np
import pytest

from labrig.conventions import PAWS
from labrig.sim.truth import EVENT_KINDS, find_events


def test_every_event_kind_occurs(rig):
    counts = rig.truth.event_counts()
    print("events in the default 1000-frame trial:", counts)
    assert set(counts) == set(EVENT_KINDS)
    assert all(counts[k] > 0 for k in EVENT_KINDS), counts


def test_events_agree_with_the_truth(rig):
    t = rig.truth
    names = t.camera_names
    for e in t.events:
        c = names.index(e["camera"])
        side = rig.sides[c]
        paws = [PAWS.index(p) for p in e["paws"]]
        frames = range(e["frame"], e["frame"] + e["n_frames"])
        if e["kind"] == "hidden_paw":
            assert e["paws"][0].endswith(side)
            assert not t.visible[frames, c, paws[0]].any()
        elif e["kind"] == "collision_type_II":
            assert all(p.endswith(side) for p in e["paws"])
            d = np.linalg.norm(t.uv[frames, c, paws[0]] - t.uv[frames, c, paws[1]], axis=-1)
            assert d.max() < 50
        elif e["kind"] == "collision_type_I":
            assert e["paws"][0].endswith(side) and not e["paws"][1].endswith(side)
            assert t.visible[frames, c][:, paws].all()
        elif e["kind"] == "fast_movement":
            step = np.abs(t.uv[e["frame"], c, paws[0]] - t.uv[e["frame"] - 1, c, paws[0]])
            assert step[0] > 30 or step[1] > 15


def test_find_events_on_a_hand_made_case():
    F = 6
    uv = np.zeros((F, 1, 4, 2))
    uv[:, 0, :, 1] = 300
    uv[:, 0, 0, 0] = [500, 500, 500, 500, 500, 500]          # front_right
    uv[:, 0, 1, 0] = [300, 300, 470, 480, 300, 300]          # hind_right comes within 50 px twice
    uv[:, 0, 2, 0] = 1000
    uv[:, 0, 3, 0] = [1500, 1500, 1500, 1500, 1500, 1480]
    vis = np.ones((F, 1, 4), bool)
    vis[4, 0, 0] = False
    ev = find_events(uv, vis, ["right"], ["cam1"], 2048, 700)
    kinds = [(e["kind"], e["frame"], e["n_frames"]) for e in ev]
    assert ("collision_type_II", 2, 2) in kinds
    assert ("hidden_paw", 4, 1) in kinds
    assert ("fast_movement", 2, 1) in kinds and ("fast_movement", 4, 1) in kinds
    assert not any(k[0] == "collision_type_I" for k in kinds)
    with pytest.raises(ValueError):
        find_events(uv[:, :, :3], vis, ["right"], ["cam1"], 2048, 700)
