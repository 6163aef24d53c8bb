"""Public entry point of the tracker: ``track_trial(trial or source, init, ...) -> TrackingRun``.

Accepts a trial path, a TrialReader, a SimRig or any frame source
(labrig.track.source), the init positions (Points or a CSV path/text; rows of
later frames count as corrections), and optionally a saved run to resume from
at ``from_frame``. Progress is reported through ``progress(done, total)``;
``cancel()`` returning True stops early and the run's note says where. No I/O
besides reading frames: storing the run is labrig.store.trial.write_tracking_run.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Callable

from labrig.errors import TrackingError
from labrig.track.init import Points, init_and_corrections, read_points
from labrig.track.params import METHODS, TrackParams
from labrig.track.source import CallableSource, TrialSource, as_source
from labrig.track.templates import load_templates
from labrig.track.tracker import Tracker
from labrig.store.tracks import STATUS, TrackingRun

FrameSource = CallableSource | TrialSource

logger = logging.getLogger(__name__)


def _points(obj: Points | str | None, src: FrameSource) -> Points | None:
    if obj is None or isinstance(obj, Points):
        return obj
    return read_points(obj, src.camera_names, src.camera_sides, src.size, src.n_frames)


class TrackingSession:
    """Frame-by-frame tracking: ``step()`` tracks the next frame, optionally with corrections.

    What track_trial uses; also for callers that decide corrections while
    tracking (the accuracy benchmark corrects at truth after a major error,
    a UI could ask the user). ``finish()`` returns the TrackingRun.
    """

    def __init__(self, path_or_source: object, init: Points | str | None, *, method: str = "full",
                 params: TrackParams | dict | None = None, corrections: Points | str | None = None,
                 from_run: TrackingRun | None = None, from_frame: int | None = None, templates: dict | None = None,
                 first_frame: int = 0, clock: Callable[[], float] = time.perf_counter) -> None:
        self._clock = clock
        self._t0 = clock()
        if method not in METHODS:
            raise TrackingError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
        self.params = params if isinstance(params, TrackParams) else TrackParams.from_dict(params)
        self.source = src = as_source(path_or_source)
        init_pts = _points(init, src)
        corr = _points(corrections, src)
        if init_pts is None and from_run is None:
            raise TrackingError("tracking needs an init file (camera,paw,frame,x,y) or a saved run to resume")
        if from_frame is not None and from_run is None:
            raise TrackingError("--from-frame needs a saved tracking run to resume from")
        if method == "full" and templates is None:
            templates = load_templates()
        self._tr = tr = Tracker(src, method, self.params, templates)
        frame = None if from_run is None else (from_frame if from_frame is not None else from_run.n_frames)
        if frame is not None and frame <= first_frame:
            # re-track from the first frame: the earlier run's clicks, with the new ones over them
            if frame < first_frame:
                raise TrackingError(f"--from-frame {frame} is before the first frame {first_frame}")
            init_pts = prior_init(from_run, first_frame).merged(init_pts or Points())
        first_init, self.corrections = init_and_corrections(init_pts, corr or Points(), first_frame,
                                                            src.camera_sides)
        self.init_clicks = first_init or Points()
        self.first_frame = first_frame
        if frame is not None and frame > first_frame:
            self.start = tr.resume(from_run, frame, first_init, first_frame)
        else:
            self.start = tr.initialise(first_init, first_frame)
        if from_run is not None:
            tr.run.parent = from_run.params.get("run_name") or None
        self.next_frame = self.start
        self.note = ""

    @property
    def run(self) -> TrackingRun:
        return self._tr.run

    def step(self, corrections: dict | None = None) -> int:
        """Track frame ``next_frame``; corrections {(camera_index, paw_index): (x, y)} at it. Returns it."""
        n = self.next_frame
        if n >= self.source.n_frames:
            raise TrackingError(f"no frame {n}: the trial has {self.source.n_frames}")
        given = self.corrections.at(n)
        for (c, p), xy in (corrections or {}).items():
            given[c, p] = xy
            self.corrections.rows[(n, c, p)] = xy
        self._tr.step(n, given)
        self.next_frame = n + 1
        return n

    def finish(self) -> TrackingRun:
        tr, run = self._tr, self._tr.run
        if self.next_frame > self.start:
            tr.finish_run(self.next_frame - 1, self.start)
        run.note = self.note
        run.runtime_s = float(self._clock() - self._t0)
        run.params = {**self.params.to_dict(), "first_frame": self.first_frame,
                      "reference_colours": {f"{c},{p}": list(map(float, v)) for (c, p), v in tr.ref_colour.items()},
                      "forward": {str(c): v for c, v in tr.forward.items()},
                      "appearance_model": tr.appearance.to_dict() if tr.appearance is not None else None,
                      "corrections": [[f, c, p, float(x), float(y)]
                                      for (f, c, p), (x, y) in sorted(self.corrections.rows.items())],
                      "init": [[f, c, p, float(x), float(y)]
                               for (f, c, p), (x, y) in sorted(self.init_clicks.rows.items())],
                      "timing_s": {"frame_io": tr.io_s, "total": run.runtime_s},
                      "frames_tracked": [int(self.start), int(self.next_frame)]}
        return run


def prior_init(run: TrackingRun, first_frame: int) -> Points:
    """The init clicks of a stored run (as the user gave them), or its corrected positions at the first frame."""
    rows = run.params.get("init")
    if rows:
        return Points({(int(f), int(c), int(p)): (float(x), float(y)) for f, c, p, x, y in rows})
    out = {}
    for c in range(run.xy.shape[1]):
        for p in range(run.xy.shape[2]):
            if run.status[first_frame, c, p] == STATUS["corrected"]:
                out[first_frame, c, p] = tuple(float(v) for v in run.xy[first_frame, c, p])
    return Points(out)


def track_trial(path_or_source: object, init: Points | str | None, *, method: str = "full",
                params: TrackParams | dict | None = None, corrections: Points | str | None = None,
                from_run: TrackingRun | None = None, from_frame: int | None = None, templates: dict | None = None,
                first_frame: int = 0, last_frame: int | None = None,
                progress: Callable[[int, int], None] | None = None, cancel: Callable[[], bool] | None = None,
                clock: Callable[[], float] = time.perf_counter) -> TrackingRun:
    """Track the four paws of a trial; returns a new TrackingRun (nothing is written).

    method: 'full' (3D KF + splines), 'slic3d' (3D KF, no splines), 'slic2d'
    (2D KF per camera). templates: {'front': Template, 'hind': Template} or
    None for the default pair shipped with labrig (needed by 'full' only).
    from_run + from_frame: keep from_run's frames before from_frame and track on.
    last_frame: stop after this frame.
    """
    ses = TrackingSession(path_or_source, init, method=method, params=params, corrections=corrections,
                          from_run=from_run, from_frame=from_frame, templates=templates,
                          first_frame=first_frame, clock=clock)
    n_all = ses.source.n_frames
    end = n_all if last_frame is None else min(n_all, int(last_frame) + 1)
    start = ses.next_frame
    logger.info("tracking frames %d-%d of %d cameras (%s)", start, end - 1,
                len(ses.source.camera_names), method)
    while ses.next_frame < end:
        if cancel is not None and cancel():
            ses.note = f"cancelled at frame {ses.next_frame}"
            break
        ses.step()
        if progress is not None:
            progress(ses.next_frame, end)
    run = ses.finish()
    logger.info("tracked %d frames%s", ses.next_frame - start, f" ({ses.note})" if ses.note else "")
    return run
