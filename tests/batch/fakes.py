"""A small real tracker for the batch tests: reads the trial's frames and builds a TrackingRun.

It finds the bright column that tests.export.synth draws in every frame and
reports it as every paw's x, so the stored run proves the frames were read.
Options: ``sleep`` (s per trial, to interrupt a batch), ``fail_names``
(trial file names for which it raises ValueError).
"""
from __future__ import annotations

import time

import numpy as np

from labrig.errors import TrackingError
from labrig.store.tracks import STATUS, TrackingRun


def column_tracker(reader, init, *, sleep: float = 0.0, fail_names=(), method: str = "fake"):
    if init is None:
        raise TrackingError("tracking needs an init file (camera,paw,frame,x,y)")
    if reader.path.name in fail_names:
        raise ValueError(f"synthetic failure on {reader.path.name}")
    run = TrackingRun.empty(reader.n_frames, len(reader.cameras), method=method,
                            camera_names=reader.camera_names, note=f"init={init}")
    for c in range(len(reader.cameras)):
        missing = reader.missing(c)
        for f in range(reader.n_frames):
            if missing[f]:
                run.status[f, c] = STATUS["missing_frame"]
                continue
            col = int(np.argmax(reader.crop(c, f, 0, 1, 0, reader.cameras[c].width)[0, :, 0]))
            run.xy[f, c, :, 0] = col
            run.xy[f, c, :, 1] = 0.0
            run.status[f, c] = STATUS["detected"]
    time.sleep(sleep)
    return run
