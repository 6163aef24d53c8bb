import numpy as np
import pytest

from labrig.errors import TrackingError
from labrig.track.pipeline import track_trial
from labrig.track.source import CallableSource
from labrig.track.templates import build_template
from labrig.store.tracks import STATUS

from .synth import SynthRig

OWN = np.zeros((4, 4), bool); OWN[:2, :2] = OWN[2:, 2:] = True


@pytest.fixture(scope="module")
def rig():
    return SynthRig(n_frames=60)


@pytest.fixture(scope="module")
def templates():
    r = SynthRig(n_frames=200)
    return {"front": build_template(r.uv[:, 0, 0, 0], r.uv[:, 0, 0, 1]),
            "hind": build_template(r.uv[:, 0, 1, 0], r.uv[:, 0, 1, 1])}


def _err(run, rig):
    return np.linalg.norm(run.xy - rig.uv[:run.n_frames], axis=-1)[:, OWN]


@pytest.mark.parametrize("method", ["full", "slic3d", "slic2d"])
def test_methods_track_the_synthetic_rig(rig, templates, method):
    run = track_trial(rig, rig.init_csv(), method=method, templates=templates)
    e = _err(run, rig)
    assert np.nanmedian(e) < 2.0 and np.all(e < 15)
    assert run.method == method and run.camera_names == rig.camera_names
    d3 = np.linalg.norm(run.xyz - rig.xyz, axis=-1)
    assert np.nanmedian(d3) < 3.0
    assert np.all(run.status[0][OWN] == STATUS["corrected"])
    assert np.all(run.status[1:][:, OWN] == STATUS["detected"])
    assert np.all(run.status[:, ~OWN] == STATUS["lost"])           # a camera never tracks the other side
    assert np.nanmax(run.residual[1:]) < 3.0
    assert "reference_colours" in run.params


def test_missing_frames_are_marked_and_tracked_through(rig):
    missing = np.zeros((4, rig.n_frames), bool); missing[1, 10:14] = True
    src = CallableSource(rig.render_rgb, rig.n_frames, rig.calibration, camera_sides=rig.sides, missing=missing)
    run = track_trial(src, rig.init_csv(), method="slic3d")
    assert np.all(run.status[10:14, 1, :2] == STATUS["missing_frame"])
    assert np.all(np.isnan(run.xy[10:14, 1, :2]))
    assert np.all(run.status[10:14, 0, :2] == STATUS["detected"])   # the pair camera carries the paw
    assert np.all(_err(run, rig)[15:] < 15)


def test_no_calibration_and_init_frame_missing(rig):
    src = CallableSource(rig.render_rgb, rig.n_frames, None, camera_names=rig.camera_names,
                         camera_sides=rig.sides, size=rig.size)
    with pytest.raises(TrackingError, match="no calibration"):
        track_trial(src, rig.init_csv(), method="slic3d")
    missing = np.zeros((4, rig.n_frames), bool); missing[2, 0] = True
    src = CallableSource(rig.render_rgb, rig.n_frames, rig.calibration, camera_sides=rig.sides, missing=missing)
    with pytest.raises(TrackingError, match="has no frame 0"):
        track_trial(src, rig.init_csv(), method="slic3d")
    with pytest.raises(TrackingError, match="no position at frame 0"):
        track_trial(rig, "\n".join(rig.init_csv().splitlines()[:-1]) + "\n", method="slic3d")
    with pytest.raises(TrackingError, match="unknown method"):
        track_trial(rig, rig.init_csv(), method="magic")


def test_corrections_resume_and_cancel(rig):
    base = track_trial(rig, rig.init_csv(), method="slic3d", last_frame=30)
    assert base.params["frames_tracked"] == [1, 31]
    # a correction deliberately 6 px off is taken as given at its frame and re-seeds the filter
    x, y = rig.uv[20, 0, 0] + [6, 0]
    corr = f"camera,paw,frame,x,y\n1,front_right,20,{x},{y}\n"
    run = track_trial(rig, rig.init_csv(), method="slic3d", corrections=corr, last_frame=30)
    assert run.status[20, 0, 0] == STATUS["corrected"]
    assert run.xy[20, 0, 0] == pytest.approx([x, y], abs=0.01)
    assert run.status[21, 0, 0] == STATUS["detected"] and _err(run, rig)[21:31].max() < 15
    # resume: frames before 25 are copied from the saved run, the rest tracked again
    res = track_trial(rig, None, method="slic3d", from_run=base, from_frame=25)
    assert np.array_equal(res.xy[:25], base.xy[:25], equal_nan=True)
    assert res.params["frames_tracked"] == [25, rig.n_frames]
    assert np.all(_err(res, rig)[25:] < 15)
    calls = []
    cut = track_trial(rig, rig.init_csv(), method="slic2d", progress=lambda d, t: calls.append(d),
                      cancel=lambda: len(calls) >= 5)
    assert cut.note == "cancelled at frame 6" and calls == [2, 3, 4, 5, 6]
    assert np.all(cut.status[6:] == STATUS["lost"])
    with pytest.raises(TrackingError, match="needs a saved tracking run"):
        track_trial(rig, rig.init_csv(), from_frame=10)
