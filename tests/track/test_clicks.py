"""A click is a fact: init points and corrections are used where the user put them (issue 12, part 1)."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from labrig.conventions import PAWS
from labrig.track.click import read_click
from labrig.track.detect import reference_colour
from labrig.track.params import TrackParams
from labrig.track.pipeline import TrackingSession, track_trial
from labrig.store.tracks import STATUS

from .synth import SynthRig

PINK, LEG, BELT = (236, 148, 170), (58, 50, 50), (104, 206, 64)


def _paw_next_to_leg():
    """A pink paw on a green belt with a darker leg coming down onto its back end (as in the
    finding init-snap-onto-leg.png); the paw's lowest point is at (100, 68)."""
    img = np.empty((120, 200, 3), np.uint8); img[:] = BELT
    cv2.line(img, (70, 10), (92, 58), LEG, 9)
    cv2.ellipse(img, (100, 62), (16, 6), 0, 0, 360, PINK, -1)
    return img


def _crop_fn(img):
    return lambda x0, y0, x1, y1: img[y0:y1, x0:x1]


def test_an_exact_click_next_to_a_darker_leg_stays_where_it_is():
    img = _paw_next_to_leg()
    params = TrackParams()
    assert tuple(img[57, 90]) == PINK and tuple(img[55, 90]) == LEG      # the click is on the paw, by the leg
    for click in [(100.0, 68.5), (90.0, 57.0), (86.0, 60.0)]:
        colour, xy = reference_colour(_crop_fn(img), click, params=params, size=(200, 120), snap=True)
        moved = np.hypot(xy[0] - click[0], xy[1] - click[1])
        assert moved <= params.snap_max_px + 1e-9                        # at most a few px ...
        assert tuple(img[int(round(min(xy[1], 68))), int(round(xy[0]))]) == PINK   # ... on the paw's own pixels
        assert colour[2] > 200 and colour[2] - colour[0] > 60            # the paw's colour, not the leg's
    colour, xy = reference_colour(_crop_fn(img), (100.0, 68.5), params=params, size=(200, 120), snap=True)
    assert xy == (100.0, 68.5)                                           # already on the tip: not moved
    off = TrackParams(snap=False)
    assert reference_colour(_crop_fn(img), (90.0, 57.0), params=off, size=(200, 120), snap=False)[1] == (90.0, 57.0)


def test_the_refinement_moves_toward_the_tip_inside_the_paw_only():
    img = _paw_next_to_leg()
    got = read_click(img, (0, 0), (100.0, 62.0), median_ksize=3, hue_tol=12.0, min_red=0.3, refine=True,
                     max_px=3.0, on_tip_px=1.5, tip_offset=1.0)
    assert got.on_paw and got.point[1] > 62.0 and abs(got.point[0] - 100.0) < 0.5   # down, toward the tip
    assert np.hypot(got.point[0] - 100.0, got.point[1] - 62.0) == pytest.approx(3.0)
    assert got.tip[1] == pytest.approx(69.0, abs=1.0)
    # a click on the leg is not moved onto the paw (another blob)
    leg = read_click(img, (0, 0), (78.0, 27.0), median_ksize=3, hue_tol=12.0, min_red=0.3, refine=True,
                     max_px=3.0, on_tip_px=1.5, tip_offset=1.0)
    assert np.hypot(leg.point[0] - 78.0, leg.point[1] - 27.0) <= 3.0 + 1e-9
    assert tuple(img[int(round(leg.point[1])), int(round(leg.point[0]))]) == LEG


def test_init_clicks_are_honoured_at_frame_0():
    rig = SynthRig(n_frames=12)
    ses = TrackingSession(rig, rig.init_csv(), method="slic3d")
    own = rig.uv[0].copy()
    got = ses.run.xy[0]
    for c in range(4):
        for p in range(4):
            if (p < 2) == (c < 2):
                assert np.hypot(*(got[c, p] - own[c, p])) <= 1.5                 # clicks on the tip stay


def test_a_correction_at_frame_0_is_honoured_and_from_frame_accepts_0_and_1():
    rig = SynthRig(n_frames=14)
    first = track_trial(rig, rig.init_csv(), method="slic3d")
    wrong = dict(first.params)
    # a user corrects camera 1's front paw at frame 0 (the init click was 6 px off)
    x, y = rig.uv[0, 0, 0]
    bad = rig.init_csv().replace(f"1,front_right,0,{x:.2f},{y:.2f}", f"1,front_right,0,{x + 6:.2f},{y:.2f}")
    assert bad != rig.init_csv()
    off = track_trial(rig, bad, method="slic3d", params={"snap": False})
    assert off.xy[0, 0, 0] == pytest.approx([x + 6, y], abs=0.01)
    corr = f"camera,paw,frame,x,y\n1,front_right,0,{x:.3f},{y:.3f}\n"
    fixed = track_trial(rig, bad, method="slic3d", corrections=corr, params={"snap": False})
    assert fixed.xy[0, 0, 0] == pytest.approx([x, y], abs=0.01)          # the correction, not the init
    assert fixed.status[0, 0, 0] == STATUS["corrected"]
    off.params["run_name"] = "run_001"
    again = track_trial(rig, None, method="slic3d", from_run=off, from_frame=0, corrections=corr,
                        params={"snap": False})
    assert again.xy[0, 0, 0] == pytest.approx([x, y], abs=0.01)          # re-tracked from a corrected first frame
    assert again.xy[0, 1, 0] == pytest.approx(off.xy[0, 1, 0], abs=0.01)  # the other clicks as before
    assert again.parent == "run_001"
    one = track_trial(rig, None, method="slic3d", from_run=fixed, from_frame=1)
    np.testing.assert_array_equal(one.xy[0], fixed.xy[0])
    assert wrong["init"] and len(wrong["init"]) == 8                      # a run keeps its init clicks


def test_a_partial_correction_at_frame_1_is_a_correction_not_an_init():
    rig = SynthRig(n_frames=10)
    x, y = rig.uv[1, 2, 2]
    corr = f"camera,paw,frame,x,y\n3,front_left,1,{x + 2:.3f},{y:.3f}\n"
    run = track_trial(rig, rig.init_csv(), method="slic3d", corrections=corr)
    assert run.xy[1, 2, 2] == pytest.approx([x + 2, y], abs=0.01) and run.status[1, 2, 2] == STATUS["corrected"]


def test_clicks_off_the_paw_seed_every_paw_with_a_lens_model_on_one_camera_only():
    """The TUI session's failure ('cannot seed front_right at frame 0: it needs a position in both
    cameras'): unzoomed clicks a few px off the paws, and a calibration whose fit chose a lens model
    for one camera only (labrig.calibrate.rig stores all-zero rows, f = 0, for the others). Every click
    is used where it was put (refined by at most snap_max_px) and every paw is seeded."""
    rig = SynthRig(n_frames=8)
    dist = np.zeros((4, 7))
    dist[0] = [240.0, 100.0, 500.0, 1e-6, 0, 0, 0]          # camera 1: a lens model (practically straight)
    rig.calibration.distortion = dist
    rows = ["camera,paw,frame,x,y"]
    clicks = {}
    for c in range(4):
        for p in range(4):
            if (p < 2) == (c < 2):
                x, y = rig.uv[0, c, p] + [(-3.0, 2.0), (2.5, -2.5), (3.0, 1.0), (-2.0, -3.0)][p]
                rows.append(f"{c + 1},{PAWS[p]},0,{x:.2f},{y:.2f}")
                clicks[c, p] = (x, y)
    params = TrackParams()
    run = track_trial(rig, "\n".join(rows) + "\n", method="slic3d")
    for (c, p), xy in clicks.items():
        assert np.hypot(*(run.xy[0, c, p] - xy)) <= params.snap_max_px + 0.01, (c, p, run.xy[0, c, p], xy)
    assert np.all(np.isfinite(run.xyz[0]))
