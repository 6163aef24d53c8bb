"""Ground truth against the renderer: visible paw centres are painted pink by the paw itself."""
from __future__ import annotations

import numpy as np

from labrig.conventions import PAWS


def is_pink(px):
    r, g, b = (int(v) for v in px)
    return r > 150 and r - g > 45 and b > g


def _frames_with_hidden(rig, n=3):
    hidden = rig.truth.visible.sum(axis=(1, 2)) < 14
    return list(np.flatnonzero(hidden)[:: max(1, hidden.sum() // n)][:n])


def test_visible_paws_are_pink_and_hidden_paws_are_covered(quiet_rig):
    rig = quiet_rig
    t = rig.truth
    frames = sorted(set([0, 250, 600] + _frames_with_hidden(rig)))
    n_vis = n_hid = 0
    for f in frames:
        for c in range(4):
            rgb = rig.render_rgb(c, f)
            labels = rig.render_labels(c, f)
            for p in range(4):
                x, y = np.rint(t.uv[f, c, p]).astype(int)
                if not (0 <= x < rig.width and 0 <= y < rig.height):
                    assert not t.visible[f, c, p]
                    continue
                own = labels[y, x] == rig.primitives.paw_index[p] + 1
                if t.visible[f, c, p]:
                    n_vis += 1
                    assert own, (f, c, PAWS[p])
                    assert is_pink(rgb[y, x]), (f, c, PAWS[p], rgb[y, x])
                else:
                    n_hid += 1
                    assert not own, (f, c, PAWS[p])
                    assert labels[y, x] != 0                 # something of the mouse covers it
    assert n_vis > 40 and n_hid > 3


def test_truth_shapes_and_projection(rig):
    t = rig.truth
    F = rig.n_frames
    assert t.xyz.shape == (F, 4, 3) and t.uv.shape == (F, 4, 4, 2) and t.visible.shape == (F, 4, 4)
    for c, cam in enumerate(rig.cameras):
        np.testing.assert_allclose(t.uv[:, c], cam.project(t.xyz))
    # Paws of a camera's own side are seen far more often than the other side's.
    own = np.array([[p.endswith(s) for p in PAWS] for s in rig.sides])      # (C, 4)
    vis = t.visible.mean(axis=0)
    assert vis[own].mean() > 0.8 and vis[~own].mean() < vis[own].mean()


def test_paw_sizes_in_pixels(quiet_rig):
    """Paws are tens of pixels across; the smallest visible front paw blobs are ~50-150 px."""
    labels = quiet_rig.render_labels(0, 120)
    areas = [(labels == quiet_rig.primitives.paw_index[p] + 1).sum() for p in range(4)]
    hind = max(areas[1], areas[3])
    assert 200 < hind < 2000
    assert min(a for a in (areas[0], areas[2]) if a > 0) < 400


def test_truth_round_trips_through_npz(rig, tmp_path):
    from labrig.sim.truth import GroundTruth
    t = rig.truth
    t.save_npz(tmp_path / "t.npz")
    u = GroundTruth.load_npz(tmp_path / "t.npz")
    np.testing.assert_array_equal(u.uv, t.uv)
    np.testing.assert_array_equal(u.visible, t.visible)
    assert u.events == t.events and u.camera_names == t.camera_names


def test_distorted_truth_follows_the_distorted_image():
    from labrig.sim.rig import SimRig
    d = SimRig(seed=0, n_frames=1000, distortion=True, noise=0.0)
    t = d.truth
    hits = total = 0
    for f in (100, 400):
        for c in range(4):
            labels = d.render_labels(c, f)
            for p in range(4):
                if t.visible[f, c, p]:
                    x, y = np.rint(t.uv[f, c, p]).astype(int)
                    total += 1
                    hits += labels[y, x] == d.primitives.paw_index[p] + 1
    assert total > 15 and hits / total > 0.9
