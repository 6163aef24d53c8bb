"""A lost paw is searched for again (part 5); the paws are found without a click (part 6)."""
from __future__ import annotations

import numpy as np

from labrig.track.autostart import find_paws
from labrig.track.pipeline import TrackingSession
from labrig.track.source import CallableSource
from labrig.store.tracks import STATUS

from .synth import SynthRig


def _lose(ses, paw, shift_mm):
    """Make a paw lost: its filter far off along the belt, not moving, coasting beyond max_coast."""
    tr = ses._tr
    tr.filter3d[paw].x[0] += shift_mm
    tr.filter3d[paw].x[3:] = 0.0
    tr.coasting[paw] = tr.params.max_coast + 1


def _recovered_after(params, frames=6):
    rig = SynthRig(n_frames=40)
    ses = TrackingSession(rig, rig.init_csv(), method="slic3d", params=params)
    _lose(ses, 0, 60.0)
    for _ in range(frames):
        ses.step()
    run = ses.run
    n = ses.next_frame - 1
    return run, rig, n


def test_a_lost_paw_is_found_again_by_the_wider_search():
    run, rig, n = _recovered_after({})
    assert any(e["kind"] == "recovered" and e["paws"] == ["front_right"] for e in run.events)
    for c in (0, 1):
        assert run.status[n, c, 0] == STATUS["detected"]
        assert np.hypot(*(run.xy[n, c, 0] - rig.uv[n, c, 0])) < 4.0
    # without it (and without holding the coasting prediction near the other paws): still lost
    off, rig, n = _recovered_after({"recover_widen": 1.0, "coast_band_mm": None})
    assert all(off.status[n, c, 0] == STATUS["lost"] for c in (0, 1))
    assert not any(e["kind"] == "recovered" for e in off.events)


def test_automatic_start_finds_the_four_paws_of_a_clear_first_frame():
    from labrig.sim.rig import SimRig
    from labrig.track.source import as_source
    rig = SimRig(seed=0, n_frames=3)                # the simulated rig (its cameras at two heights per side)
    found = find_paws(as_source(rig))
    assert found.unsure == []
    assert len(found.points) == 8
    for (c, p), xy in found.points.items():
        assert np.hypot(*(xy - rig.truth.uv[0, c, p])) < 2.5
    assert max(found.reproj_px.values()) < 3.0


def test_automatic_start_names_the_paw_it_is_unsure_of():
    from labrig.sim.rig import SimRig
    rig = SimRig(seed=0, n_frames=3)

    def frame(c, f):
        img = rig.render_recorded(c, f)
        if c in (2, 3):                             # front_left is hidden (e.g. behind the chest) in both cameras
            u, v = rig.truth.uv[f, c, 2]
            img[max(0, int(v) - 22):int(v) + 4, max(0, int(u) - 24):int(u) + 25] = (104, 206, 64)
        return img
    src = CallableSource(frame, rig.n_frames, rig.calibration, camera_sides=rig.sides)
    found = find_paws(src)
    assert "front_left" in found.unsure
    assert "front_right" not in found.unsure and "hind_right" not in found.unsure
    assert (0, 0) in found.points and (2, 2) not in found.points


def rig_source(rig):
    return CallableSource(rig.render_rgb, rig.n_frames, rig.calibration, camera_sides=rig.sides)


def _write_trial(rig, path, n):
    from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter
    W, H = rig.size
    cams = [CameraSpec(nm, W, H, bayer=None, side=s) for nm, s in zip(rig.camera_names, rig.sides)]
    path.parent.mkdir(parents=True, exist_ok=True)
    w = TrialWriter.create(path, cameras=cams, n_frames=n, rate_hz=250.0, meta=TrialMeta("m1", "s1", path.stem, "test"),
                           calibration=rig.calibration, check_disk=False)
    for f in range(n):
        for c in range(4):
            w.write_frame(c, f, rgb=rig.render_rgb(c, f), counter=f, cam_timestamp=f / 250, host_time=0.0, pulse=f)
    return w.close(complete=True)


def test_automatic_start_uses_the_colours_learned_on_a_previous_trial_of_the_subject(tmp_path, capsys):
    """On a belt the rig-wide colour constants take for paw, nothing is found without a prior; with the
    subject's previous trial (tracked from clicks: its learned appearance is stored) all four paws are."""
    from labrig.cli import main
    from labrig.store.trial import read_tracking_run
    from labrig.track.subject_prior import subject_appearance
    from labrig.track.source import as_source
    belt = (180, 110, 150)
    first = SynthRig(n_frames=4, belt=belt, seed=5)
    p1 = _write_trial(first, tmp_path / "m1" / "s1" / "test-t1.h5", 4)
    (tmp_path / "i.csv").write_text(first.init_csv())
    assert main(["track", str(p1), "--init", str(tmp_path / "i.csv"), "--method", "slic3d"]) == 0
    rig = SynthRig(n_frames=4, belt=belt, seed=1, offsets=(0.2, 0.7, 0.7, 0.2))
    p2 = _write_trial(rig, tmp_path / "m1" / "s2" / "test-t2.h5", 4)
    assert find_paws(as_source(str(p2))).points == {}              # without the prior: the belt hides the paws
    prior = subject_appearance(p2)
    assert prior is not None and prior[1].name == "test-t1.h5"
    found = find_paws(as_source(str(p2)), prior=prior[0])
    assert found.unsure == [] and len(found.points) == 8
    for (c, p), xy in found.points.items():
        assert np.hypot(*(xy - rig.uv[0, c, p])) < 2.5
    capsys.readouterr()
    assert main(["track", str(p2), "--method", "slic3d"]) == 0     # no --init: started from the prior, no click
    assert "same subject" in capsys.readouterr().err
    assert read_tracking_run(p2).status[0].max() >= 0


def test_automatic_start_tells_the_sides_apart_by_the_body_midline():
    """The body's side from the camera pair (issue 12 part 6): the head's 3D (its paw-coloured snout and
    ears, paired) gives the animal's midline; a pair of blobs beyond it is the other side's paw seen
    under the body, one far out is no paw. On this tuning scene (brown-green-trot seed 3) the right
    cameras' best pair of pairs was the LEFT front paw with the right hind one: named front_right and
    hind_right and not marked unsure (169 px off); and a tuning scene whose first frame is clear
    (black-green-walk seed 3) is started without a click."""
    from labrig.sim.rig import SimRig
    from labrig.track.autostart import head_point, _side_blobs
    from labrig.track.source import as_source
    from labrig.geometry.lens import lens_coefs_of
    rig = SimRig(seed=3, n_frames=2, family="brown-green-trot")
    src = as_source(rig)
    mid = float(np.mean(rig.truth.xyz[0, :, 1]))
    for side in ("right", "left"):
        head = head_point(lens_coefs_of(rig.calibration), *_side_blobs(src, side, 0, None))
        assert head is not None and abs(head[1] - mid) < 4.0, (head, mid)
    found = find_paws(src)
    for (c, p), xy in found.points.items():
        assert np.hypot(*(xy - rig.truth.uv[0, c, p])) < 15.0, (c, p)
    clear = SimRig(seed=3, n_frames=2, family="black-green-walk")
    found = find_paws(as_source(clear))
    assert found.unsure == [] and len(found.points) == 8, found.why
    for (c, p), xy in found.points.items():
        assert np.hypot(*(xy - clear.truth.uv[0, c, p])) < 15.0         # the benchmark's WRONG_PX
