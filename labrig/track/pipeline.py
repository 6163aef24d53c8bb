"""Public entry point of the tracker: ``track_trial(trial or source, init, ...) -> TrackingRun``.

Accepts a trial path, a TrialReader, a SimRig or any frame source
(labrig.track.source), the init positions (Points or a CSV path/text; rows of
later frames count as corrections), and optionally a saved run to resume from
at ``from_frame``. Progress is reported through ``progress(done, total)``;
``cancel()`` returning True stops early and the run's note says where. No I/O
besides reading frames: storing the run is labrig.trial.write_tracking_run.
"""
from __future__ import annotations

import time

from labrig.errors import TrackingError
from labrig.track.init import Points, read_points
from labrig.track.params import METHODS, TrackParams
from labrig.track.source import as_source
from labrig.track.templates import load_templates
from labrig.track.tracker import _Tracker
from labrig.tracks import TrackingRun


def _points(obj, src) -> Points | None:
    if obj is None or isinstance(obj, Points):
        return obj
    return read_points(obj, src.camera_names, src.camera_sides, src.size, src.n_frames)


def track_trial(path_or_source, init, *, method: str = "full", params: TrackParams | dict | None = None,
                corrections=None, from_run: TrackingRun | None = None, from_frame: int | None = None,
                templates=None, first_frame: int = 0, last_frame: int | None = None,
                progress=None, cancel=None, clock=time.perf_counter) -> TrackingRun:
    """Track the four paws of a trial; returns a new TrackingRun (nothing is written).

    method: 'full' (3D KF + splines), 'slic3d' (3D KF, no splines), 'slic2d'
    (2D KF per camera). templates: {'front': Template, 'hind': Template} or
    None for the default pair shipped with labrig (needed by 'full' only).
    from_run + from_frame: keep from_run's frames before from_frame and track on.
    last_frame: stop after this frame (exclusive end = last_frame + 1).
    """
    t0 = clock()
    if method not in METHODS:
        raise TrackingError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    if not isinstance(params, TrackParams):
        params = TrackParams.from_dict(params)
    src = as_source(path_or_source)
    init_pts = _points(init, src)
    corr = _points(corrections, src)
    if init_pts is None and from_run is None:
        raise TrackingError("tracking needs an init file (camera,paw,frame,x,y) or a saved run to resume")
    if from_frame is not None and from_run is None:
        raise TrackingError("--from-frame needs a saved tracking run to resume from")
    if method == "full" and templates is None:
        templates = load_templates()
    tr = _Tracker(src, method, params, templates)
    first_init, later = (init_pts.split(first_frame) if init_pts is not None else (None, Points()))
    corr = later.merged(corr) if corr is not None else later
    if from_run is not None:
        start = tr.resume(from_run, from_frame if from_frame is not None else from_run.n_frames,
                          first_init, first_frame)
        tr.run.parent = from_run.params.get("run_name") or from_run.note or None
    else:
        start = tr.initialise(first_init, first_frame)
    end = src.n_frames if last_frame is None else min(src.n_frames, int(last_frame) + 1)
    note = ""
    done = start
    for n in range(start, end):
        if cancel is not None and cancel():
            note = f"cancelled at frame {n}"
            break
        tr.step(n, corr.at(n))
        done = n + 1
        if progress is not None:
            progress(n + 1, end)
    run = tr.run
    run.note = note
    run.runtime_s = float(clock() - t0)
    run.params = {**params.to_dict(), "first_frame": first_frame,
                  "reference_colours": {f"{c},{p}": list(map(float, v)) for (c, p), v in tr.ref0.items()},
                  "forward": {str(c): v for c, v in tr.forward.items()},
                  "corrections": [[f, c, p, float(x), float(y)] for (f, c, p), (x, y) in sorted(corr.rows.items())],
                  "timing_s": {"frame_io": tr.io_s, "total": run.runtime_s},
                  "frames_tracked": [int(start), int(done)]}
    return run
