"""Ground truth against the renderer: visible paw centres are painted pink by the paw itself; the truth is the tip."""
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
                x, y = np.rint(t.centre_uv[f, c, p]).astype(int)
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
        np.testing.assert_allclose(t.sole_uv[:, c], cam.project(t.xyz))       # the 3D tip, projected
        near = np.linalg.norm(t.uv[:, c] - t.sole_uv[:, c], axis=-1)           # the tip the camera sees: close by
        assert near.max() < 2.0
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
                    x, y = np.rint(t.centre_uv[f, c, p]).astype(int)
                    total += 1
                    hits += labels[y, x] == d.primitives.paw_index[p] + 1
    assert total > 15 and hits / total > 0.9


def test_the_truth_is_the_paw_tip_its_lowest_point(rig):
    """The tip is the lowest point of the paw: on the belt (Z = 0) in stance, below the centre by the
    paw's half height, and in the image the bottom of the paw's painted outline below its centre."""
    t = rig.truth
    st = t.stance
    z = np.abs(t.xyz[..., 2][st])
    assert (z < 1e-9).mean() > 0.95                          # (a flick lifts a stance paw for a few frames)
    centre = rig.motion.paws
    np.testing.assert_allclose(centre[..., 2] - t.xyz[..., 2], np.broadcast_to(rig.look.paw_axes[:, 2], st.shape))
    labels = rig.render_labels(0, 120)
    for p in (0, 1):
        if not t.visible[120, 0, p]:
            continue
        ys, xs = np.nonzero(labels == rig.primitives.paw_index[p] + 1)
        u, v = t.uv[120, 0, p]
        col = np.abs(xs - u) <= 1.0
        assert abs(ys[col].max() + 0.5 - v) < 1.5            # the lowest painted row below the centre


def test_the_2d_truth_is_the_bottom_of_each_cameras_painted_outline_below_its_centre():
    """Issue 12 part 2: the 2D tip is the paw's tip as each camera sees it, the bottom of its outline below
    the outline's centre (lens distortion on), not the 3D sole's projection, which lies 0.2-1.3 px inside
    the outline by the camera's view (what one tracker offset could not fit in every camera)."""
    from labrig.sim.rig import SimRig
    rig = SimRig(seed=0, n_frames=90, distortion=True, noise=0.0)
    t = rig.truth
    dv: dict[int, list] = {c: [] for c in range(4)}
    du: dict[int, list] = {c: [] for c in range(4)}
    for f in range(0, 90, 4):
        for c in range(4):
            labels = rig.render_labels(c, f)
            for p in range(4):
                if not t.visible[f, c, p]:
                    continue
                own = rig.primitives.paw_index[p] + 1
                mask = labels == own
                u, v = t.uv[f, c, p]
                col = int(round(u))
                ys = np.flatnonzero(mask[:, col])
                if ys.size and labels[ys.max() + 1, col] == 0:                 # the outline's bottom is seen there
                    dv[c].append(ys.max() + 0.5 - v)                           # (a pixel centre is 0.5 inside, mean)
                ys, xs = np.nonzero(mask)
                ring = labels[max(ys.min() - 1, 0):ys.max() + 2, max(xs.min() - 1, 0):xs.max() + 2]
                if set(np.unique(ring).tolist()) <= {0, own, rig.primitives.n_ellipsoids + p + 1}:                  # nothing but its leg touches it
                    du[c].append(xs.mean() - u)
    for c in range(4):
        assert len(dv[c]) > 15 and abs(np.mean(dv[c])) < 0.2, (c, len(dv[c]), np.mean(dv[c]))
        assert len(du[c]) > 5 and abs(np.mean(du[c])) < 0.1, (c, len(du[c]), np.mean(du[c]))


def test_a_family_draws_its_scene_and_is_deterministic():
    from labrig.sim.family import HELD_OUT, TUNING, draw_scene
    from labrig.sim.rig import SimRig
    assert set(HELD_OUT).isdisjoint(TUNING) and len(HELD_OUT) >= 3
    a, b = draw_scene("white-blue-trot", 5), draw_scene("white-blue-trot", 5)
    assert a == b and a.coat == "white" and a.gait == "trot" and a != draw_scene("white-blue-trot", 6)
    r = SimRig(seed=5, n_frames=40, family="white-blue-trot")
    assert "simulated Lego calibration" in r.calibration.source
    exact = np.stack([c.dlt for c in r.cameras])
    assert not np.allclose(r.calibration.coefs, exact)                  # not the exact matrices
    uv = r.calibration.coefs                                            # ... but close to them
    from labrig.geometry.dlt import project
    err = np.linalg.norm(project(uv, r.truth.xyz[10]) - np.transpose(r.truth.uv[10], (1, 0, 2)), axis=-1)
    assert np.median(err) < 3.0
    assert 300.0 <= r.truth.belt_speed.min() and r.truth.belt_speed.max() <= 600.0
