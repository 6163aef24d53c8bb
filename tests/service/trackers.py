"""Small trackers for the service tests (importable by Dask worker processes through PYTHONPATH).

``reading_tracker`` reads every frame of camera 0 (so a run proves the trial
was read), takes ``seconds`` (default 3 s: long enough to kill a worker while
it is busy) and returns a TrackingRun; ``failing_tracker`` always raises.
"""
from __future__ import annotations

import time

import numpy as np

from labrig.store.tracks import STATUS, TrackingRun


def reading_tracker(reader, init, *, seconds: float = 3.0, **_options):
    if init is None:
        raise ValueError("no init file")
    t_end = time.monotonic() + seconds
    run = TrackingRun.empty(reader.n_frames, len(reader.cameras), method="test-reading",
                            camera_names=reader.camera_names, note=f"init={init}")
    for f in range(reader.n_frames):
        img = reader.rgb(0, f)
        run.xy[f, 0, :, 0] = float(np.argmax(img[..., 1].max(axis=0)))
        run.xy[f, 0, :, 1] = 0.0
        run.status[f, 0] = STATUS["detected"]
    while time.monotonic() < t_end:
        time.sleep(0.05)
    return run


def quick_tracker(reader, init, **options):
    return reading_tracker(reader, init, seconds=0.0)


def failing_tracker(reader, init, **_options):
    raise RuntimeError("synthetic tracker failure")
