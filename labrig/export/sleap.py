"""SLEAP export: one ``.slp`` project holding a tracking run as predictions on the plain videos.

Written with sleap-io (``pip install sleap-io``, the ``labrig[sleap]``
extra), read back by it and by SLEAP. Layout:

* one skeleton ``labrig_paws`` whose nodes are the four paws
  (labrig.conventions.PAWS: front_right, hind_right, front_left, hind_left),
  edges front-hind on each side;
* one video per camera, the plain videos of :mod:`labrig.export.video`
  (linked by file name, relative to the .slp's folder, so the export folder
  can be moved as a whole);
* per camera and frame with at least one paw position, one
  ``PredictedInstance`` of track ``mouse``: the four paws as its points
  (NaN = no position in that camera), the per-point score being the DLC
  likelihood of :mod:`labrig.export.dlc` (1 measured, 0.5 inferred, 0 none).

Pixels are labrig's (0-based pixel centres, upper-left origin), which is also
SLEAP's convention; frame k of a video is trial row k.
"""
from __future__ import annotations

import logging
import os
from pathlib import Path

import numpy as np

from labrig.conventions import PAWS
from labrig.errors import ConfigError, TrackingError
from labrig.export.dlc import likelihood
from labrig.store.tracks import TrackingRun

logger = logging.getLogger(__name__)

SKELETON = "labrig_paws"
TRACK = "mouse"
EDGES = (("front_right", "hind_right"), ("front_left", "hind_left"))


def _sio():
    try:
        import sleap_io
    except ImportError as exc:
        raise ConfigError("SLEAP export needs sleap-io: pip install sleap-io (or pip install 'labrig[sleap]')") from exc
    return sleap_io


def build_labels(run: TrackingRun, videos: list[Path], frame_shape: list[tuple[int, int]], *,
                 relative_to: Path | None = None, source: str = ""):
    """A sleap_io.Labels of *run* on one video per camera (``frame_shape``: (H, W) per camera)."""
    sio = _sio()
    if len(videos) != run.n_cameras:
        raise TrackingError(f"{len(videos)} videos for a run of {run.n_cameras} cameras")
    skeleton = sio.Skeleton(nodes=list(PAWS), edges=[list(e) for e in EDGES], name=SKELETON)
    track = sio.Track(name=TRACK)
    svideos = []
    for path, (h, w) in zip(videos, frame_shape):
        name = os.path.relpath(path, relative_to) if relative_to is not None else str(path)
        v = sio.Video(filename=name, open_backend=False)
        v.backend_metadata["shape"] = (run.n_frames, h, w, 3)
        svideos.append(v)
    frames = []
    for c, video in enumerate(svideos):
        xy = run.xy[:, c].astype(np.float64)                     # (F, P, 2)
        lk = likelihood(run.status[:, c], xy)                    # (F, P)
        for f in np.flatnonzero(np.any(np.isfinite(xy[..., 0]), axis=1)):
            known = np.isfinite(xy[f, :, 0])
            inst = sio.PredictedInstance.from_numpy(xy[f], skeleton, point_scores=lk[f],
                                                    score=float(lk[f][known].mean()), track=track,
                                                    tracking_score=1.0)
            frames.append(sio.LabeledFrame(video=video, frame_idx=int(f), instances=[inst]))
    prov = {"software": "labrig", "tracking_method": run.method, "source": source,
            "pixels": "0-based pixel centres, upper-left origin; video frame k = trial row k"}
    return sio.Labels(labeled_frames=frames, videos=svideos, skeletons=[skeleton], tracks=[track],
                      provenance=prov)


def write_sleap(run: TrackingRun, reader, videos: list[Path], path: str | Path, *, source: str = "") -> list[Path]:
    """Write *run* as a .slp linked to *videos* (one per camera of *reader*); returns [path]."""
    sio = _sio()
    path = Path(path)
    if run.n_frames != reader.n_frames:
        raise TrackingError(f"the run has {run.n_frames} frames but the trial {reader.n_frames}")
    shapes = [(c.height, c.width) for c in reader.cameras]
    labels = build_labels(run, [Path(v) for v in videos], shapes, relative_to=path.parent, source=source)
    sio.save_slp(labels, str(path), verbose=False)
    logger.info("wrote %s: %d labeled frames on %d videos", path, len(labels.labeled_frames), len(videos))
    return [path]
