"""The tracker's gap filling: a paw seen again after a short gap is interpolated back over the gap."""
import types

import numpy as np

from labrig.track.gaps import fill_gap, redraw_emerging
from labrig.store.tracks import STATUS, TrackingRun

S = STATUS


def _tracker(status_row, xy_row, fill_gap_frames=12, fill_remapped=True):
    F = len(status_row)
    run = TrackingRun.empty(F, 1, method="full", camera_names=["cam1"], labrig_version="test")
    run.status[:, 0, 0] = status_row
    run.xy[:, 0, 0] = xy_row
    kinds = (S["predicted"], S["remapped"]) if fill_remapped else (S["predicted"],)
    return types.SimpleNamespace(max_gap=fill_gap_frames, kinds=kinds, run=run), run


def _fill(fake, n, last=False):
    return fill_gap(fake.run.xy, fake.run.status, n, 0, 0, fake.max_gap, fake.kinds, last=last)


def test_a_short_gap_between_detections_becomes_a_smooth_curve_through_both_ends():
    d, pr = S["detected"], S["predicted"]
    truth = np.column_stack([10.0 * np.arange(8), np.full(8, 50.0)])        # 10 px per frame along u
    xy = truth.copy(); xy[3:6] = [[99, 99], [99, 99], [99, 99]]            # the predictions were wrong
    fake, run = _tracker([d, d, d, pr, pr, pr, d, d], xy)
    assert _fill(fake, 6) == []                                            # waits for the frame after
    assert _fill(fake, 7) == [3, 4, 5]
    assert list(run.status[3:6, 0, 0]) == [S["interpolated"]] * 3
    assert np.allclose(run.xy[3:6, 0, 0], truth[3:6], atol=1e-6)           # constant velocity is exact
    assert np.allclose(run.xy[[2, 6], 0, 0], truth[[2, 6]])                 # the detections are untouched


def test_gaps_that_are_too_long_or_open_or_lost_are_left_alone():
    d, pr, lost = S["detected"], S["predicted"], S["lost"]
    xy = np.column_stack([np.arange(20.0), np.zeros(20)])
    fake, run = _tracker([d] + [pr] * 13 + [d] * 6, xy, fill_gap_frames=12)
    _fill(fake, 15)
    assert (run.status[1:14, 0, 0] == pr).all()                             # 13 > 12 frames
    fake, run = _tracker([pr, pr, d, d], xy[:4])
    _fill(fake, 3)
    assert (run.status[:2, 0, 0] == pr).all()                               # no detection before the gap
    fake, run = _tracker([d, lost, d], xy[:3])
    _fill(fake, 2, last=True)
    assert run.status[1, 0, 0] == lost                                      # a lost paw is not invented
    fake, run = _tracker([d, S["remapped"], d], xy[:3], fill_remapped=False)
    _fill(fake, 2, last=True)
    assert run.status[1, 0, 0] == S["remapped"]
    fake, run = _tracker([d, S["remapped"], d], xy[:3])
    _fill(fake, 2, last=True)
    assert run.status[1, 0, 0] == S["interpolated"]                        # the trial's last frame


def test_the_end_velocity_comes_from_the_frame_after_the_gap():
    """A swing paw reappears decelerating to land: the chord's mean speed there overshoots."""
    d, pr = S["detected"], S["predicted"]
    s = np.linspace(0.0, 1.0, 11)
    u = 200.0 * s ** 3 * (10 - 15 * s + 6 * s * s)                         # a minimum-jerk swing, 200 px
    u = np.concatenate([[0.0, 0.0], u, [200.0, 200.0]])                    # at rest before and after
    xy = np.column_stack([u, np.zeros_like(u)])
    status = [d] * 3 + [pr] * 9 + [d] * 3                                  # frames 3-11 hidden
    fake, run = _tracker(status, xy.copy())
    _fill(fake, 13)
    err_after = np.abs(run.xy[3:12, 0, 0, 0] - u[3:12]).max()
    xy_chord = xy.copy(); xy_chord[13:] = np.nan                           # no frame after: chord velocity
    fake, run = _tracker(status[:13], xy_chord[:13])
    _fill(fake, 12, last=True)
    err_chord = np.abs(run.xy[3:12, 0, 0, 0] - u[3:12]).max()
    assert err_after < 0.7 * err_chord, (err_after, err_chord)


def _emerging_run(after_status, offsets=(6.0, 3.0), paw=0):
    """A paw hidden behind the body for 5 frames (10-14), then seen partly for two frames: its detections at
    15 and 16 lie 6 and 3 px ahead of the tip along travel (+u), as on the tuning gallops' front paws."""
    from .synth import SynthRig
    d, pr = S["detected"], S["predicted"]
    t = np.arange(30.0)
    truth = np.column_stack([50.0 + 2.0 * t + 0.05 * t ** 2, np.full(30, 80.0)])
    status = [d] * 10 + [pr] * 5 + after_status + [d] * 13
    run = TrackingRun.empty(30, 2, method="full", camera_names=["cam1", "cam2"], labrig_version="test")
    for cam in (0, 1):
        run.status[:, cam, paw] = status
        run.xy[:, cam, paw] = truth
        run.xy[10:15, cam, paw] = [20.0, 20.0]                        # the predictions behind the body
        run.xy[15:17, cam, paw, 0] += offsets                         # only the paw's front showed
    for n in range(1, 30):
        for cam in (0, 1):
            fill_gap(run.xy, run.status, n, cam, paw, 12, (pr, S["remapped"]), last=n == 29)
    return run, truth, SynthRig(n_frames=2).calibration.coefs[:2]


def test_a_gap_is_redrawn_past_the_two_partly_seen_detections_after_it():
    """Issue 12 point 2 (tuning gallops): a front paw coming out from behind the body is first seen partly,
    ahead of its tip; the fill that ends at that detection leads too (here > 1.5 px on average). At the end of
    the run the gap and those two detections are one curve to the third detection."""
    from labrig.track import post
    from labrig.track.params import TrackParams
    run, truth, coefs = _emerging_run([S["detected"]] * 2)
    assert (run.xy[10:17, 0, 0, 0] - truth[10:17, 0]).mean() > 1.5      # the fill inherits the lead
    post.finish_run(run, coefs, TrackParams(smooth_window=0), {"right": ([0, 1], [0])}, 29, 1)
    lead = run.xy[10:17, :, 0, 0] - truth[10:17, None, 0]
    assert np.abs(lead).max() < 0.5, np.round(lead, 2)
    assert np.all(run.status[10:17, :, 0] == S["interpolated"])
    assert np.allclose(run.xy[17:, :, 0], truth[17:, None])              # the detections after are untouched
    assert np.all(np.isnan(run.reproj[15:17, 0, :])) and np.all(np.isfinite(run.xyz[10:17, 0]))


def test_a_corrected_frame_after_a_gap_is_not_redrawn():
    """A user's click is a fact: a correction right after the gap ends the curve where it is."""
    from labrig.track import post
    from labrig.track.params import TrackParams
    run, truth, coefs = _emerging_run([S["corrected"], S["detected"]])
    before = run.xy.copy()
    post.finish_run(run, coefs, TrackParams(smooth_window=0), {"right": ([0, 1], [0])}, 29, 1)
    assert np.all(run.status[15, :, 0] == S["corrected"]) and np.array_equal(run.xy[15], before[15], equal_nan=True)
    assert np.array_equal(run.xy[10:17], before[10:17], equal_nan=True)


def test_detections_behind_the_redrawn_curve_are_kept_and_the_gap_with_them():
    """A partly seen paw shows its front, ahead of its tip; detections 6 and 3 px behind the curve say the
    curve is wrong there (tuning black-green-walk seed 1: a hind paw's tip doubling back 30 px in 4 frames)."""
    from labrig.track import post
    from labrig.track.params import TrackParams
    run, truth, coefs = _emerging_run([S["detected"]] * 2, offsets=(-6.0, -3.0))
    before = run.xy.copy()
    post.finish_run(run, coefs, TrackParams(smooth_window=0), {"right": ([0, 1], [0])}, 29, 1)
    assert np.all(run.status[15:17, :, 0] == S["detected"])
    assert np.array_equal(run.xy, before, equal_nan=True)


def test_a_frame_redrawn_and_then_smoothed_has_its_3d_computed_once_from_its_final_points(monkeypatch):
    """The end of a run redraws the gaps, then smooths: a redrawn frame is smoothed too, and its 3D was computed
    after each (the first one thrown away). It is computed once now, and comes out as the second one did."""
    from labrig.track import post
    from labrig.track.params import TrackParams
    params = TrackParams(smooth_window=5)
    sides = {"right": ([0, 1], [0])}
    ref, _, coefs = _emerging_run([S["detected"]] * 2)
    redrawn: set[int] = set()                             # the old order: redraw, 3D, smooth, 3D again
    for cam in (0, 1):
        frames = redraw_emerging(ref.xy, ref.status, cam, 0, 1, params.fill_emerging)
        ref.reproj[frames, 0, cam] = np.nan
        redrawn.update(frames)
    ref.residual[sorted(redrawn), 0] = np.nan
    post.refresh_frames(ref, coefs, sorted(redrawn), [0, 1], 0)
    changed = post.smooth_tracks(ref.xy, ref.status, params.smooth_window, start=1,
                                 keep=tuple(params.smooth_keep_px) if params.smooth_keep_px is not None else None)
    post.refresh_frames(ref, coefs, np.flatnonzero(changed[:, [0, 1], 0].any(axis=1)), [0, 1], 0)
    run, _, coefs = _emerging_run([S["detected"]] * 2)
    calls: list[tuple] = []
    real = post.xyz_from_views
    monkeypatch.setattr(post, "xyz_from_views", lambda *a, **k: calls.append(tuple(a[2][0])) or real(*a, **k))
    post.finish_run(run, coefs, params, sides, 29, 1)
    assert np.all(run.status[10:17, :, 0] == S["interpolated"]) and changed[10:17, 0, 0].all()   # both happened
    assert len(calls) == len(set(calls)) == np.count_nonzero(changed[:, [0, 1], 0].any(axis=1)), len(calls)
    for a, b in ((run.xyz, ref.xyz), (run.residual, ref.residual), (run.reproj, ref.reproj), (run.xy, ref.xy)):
        assert np.array_equal(a, b, equal_nan=True)


def test_a_gap_redrawn_over_a_swings_arc_takes_the_paws_velocities_at_its_ends():
    """Issue 12 point 2 (tuning agouti-green-gallop s3: the redrawn gaps sat 2-5 px above the tip mid-gap). The
    median step over the seen frames either side is the velocity ~1.5 frames away from the gap; in a swing's
    rise and fall it is steeper than at the gap's ends, and the curve overshot the arc (here by 2.5 px). The
    end velocities are now those of one cubic through the seen frames of both sides: on a parabolic arc the
    redrawn curve is the arc."""
    d = S["detected"]
    t = np.arange(40.0)
    ph = (t - 4) / 22
    truth = np.column_stack([100 + 9 * t, 300 - 160 * ph * (1 - ph)])     # a 40 px high arc over 22 frames
    xy = truth[:, None, None, :].copy()
    status = np.full((40, 1, 1), d)
    status[10:17] = S["interpolated"]                                        # filled straight, under the arc
    xy[10:17, 0, 0] = truth[9] + (truth[17] - truth[9]) * ((t[10:17] - 9) / 8)[:, None]
    xy[17:19, 0, 0, 0] += (5.0, 2.0)                                         # the paw emerging, partly seen
    assert redraw_emerging(xy, status, 0, 0, 1) == list(range(10, 19))
    assert np.abs(xy[10:19, 0, 0] - truth[10:19]).max() < 0.05, np.round(xy[10:19, 0, 0] - truth[10:19], 2)



def test_a_hind_paws_gap_is_not_redrawn():
    """Only a front paw comes out from behind the body partly seen; a hind paw reappears whole (tuning 9 families
    x seeds 1-2: all 8 hind-paw gaps redrawn got worse; agouti-green-gallop s1, left hind paw, frames 81-86: the
    detections at 85-86, 0.1-7 px off the tip, moved 18-20 px). The same gap as a front paw's is redrawn."""
    from labrig.track import post
    from labrig.track.params import TrackParams
    run, truth, coefs = _emerging_run([S["detected"]] * 2, paw=1)
    before = run.xy.copy()
    post.finish_run(run, coefs, TrackParams(smooth_window=0), {"right": ([0, 1], [0, 1])}, 29, 1)
    assert np.all(run.status[15:17, :, 1] == S["detected"])
    assert np.array_equal(run.xy, before, equal_nan=True)


def test_detections_off_the_curve_across_its_chord_are_kept_and_the_gap_with_them():
    """A partly seen paw shows its front, ahead of its tip along travel; detections 7 and 6 px off the curve
    across its chord and not ahead were seen whole (tuning white-grey-fast s1, left front paw, camera 2, frames
    144-149: redrawn, two frames went over 15 px, a minor error). Left as they are."""
    d = S["detected"]
    t = np.arange(40.0)
    truth = np.column_stack([100 - 9 * t, np.full(40, 400.0)])
    truth[17:19, 1] += (7.0, 6.0)                        # the paw off the line, seen whole
    xy = truth[:, None, None, :].copy()
    status = np.full((40, 1, 1), d)
    status[10:17] = S["interpolated"]
    xy[10:17, 0, 0] = truth[9] + (truth[17] - truth[9]) * ((t[10:17] - 9) / 8)[:, None]
    before = xy.copy()
    assert redraw_emerging(xy, status, 0, 0, 1) == []
    assert np.array_equal(xy, before) and np.all(status[17:19] == d)
    assert redraw_emerging(xy.copy(), status.copy(), 0, 0, 1, max_across=None) == list(range(10, 19))  # the old rule


def test_a_kept_point_in_a_gap_is_left_as_it_is_and_the_curve_starts_there():
    """A kept point (a hind paw's point remapped from its one-camera view, labrig.track.resolve) is an estimate
    better than the gap's curve: the fill keeps it and interpolates only the frames after it."""
    d, pr = S["detected"], S["predicted"]
    truth = np.column_stack([10.0 * np.arange(9), np.full(9, 50.0)])
    xy = truth.copy(); xy[4:7] = 99.0
    xy[3] = truth[3] + [0.0, 4.0]                                            # the kept point, off the chord
    fake, run = _tracker([d, d, d, pr, pr, pr, pr, d, d], xy)
    kept = np.zeros((9, 1, 1), bool); kept[3] = True
    assert fill_gap(run.xy, run.status, 8, 0, 0, fake.max_gap, fake.kinds, kept=kept) == [4, 5, 6]
    assert np.allclose(run.xy[3, 0, 0], truth[3] + [0.0, 4.0])              # kept
    assert run.status[3, 0, 0] == pr
    assert np.all(np.isfinite(run.xy[4:7, 0, 0])) and np.all(run.xy[4:7, 0, 0, 1] < 54.0)
    fake, run = _tracker([d, d, d, pr, pr, pr, pr, d, d], xy)                  # without the mark: all refilled
    assert _fill(fake, 8) == [3, 4, 5, 6]
    assert np.allclose(run.xy[3, 0, 0], truth[3], atol=1e-6)
