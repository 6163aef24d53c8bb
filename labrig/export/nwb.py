"""NWB export: one NWB file per trial with the tracks as ndx-pose (``labrig[nwb]``).

Written with pynwb and ndx-pose (>= 0.2; ``pip install pynwb ndx-pose``),
checked with nwbinspector in the tests. Contents:

* session: ``session_start_time`` = the trial's start time, ``identifier``
  = its trial id plus the run, ``session_id`` = labrig session; subject from
  the trial (``subject_id``) plus what the command line gives (species,
  sex, age...);
* frame times: row k's time from the triggerbox clock model stored in the
  trial (host time of pulse k = gain * (k + first_pulse_phase) + offset),
  relative to the session start; a trial without a valid clock fit (an
  import) gets k / rate_hz and says so in every series' description;
* devices: one ``CalibratedCamera`` per camera (K, R, t from decomposing its
  DLT; distortion_coefficients the calibration's lens model as OpenCV's
  k1, k2, p1, p2, k3 = 0, zeros for a plain DLT) whose description also holds
  the exact 11 DLT coefficients and labrig's lens row [cx, cy, f, k1, k2, p1, p2]
  (labrig.geometry.lens: the distortion acts in the DLT's normalised
  coordinates, centre cx, cy and scale f), which reproduce the tracks exactly;
* raw frames referenced, not copied: one external ``ImageSeries`` per
  camera in ``acquisition``, pointing (relative path) at the plain video
  of :mod:`labrig.export.video`, and the trial HDF5 named in the file's
  ``source_script`` / notes;
* processing module ``behavior``: the ``Skeletons`` (four paws, edges
  front-hind per side), one ``PoseEstimation`` per camera (2D, pixels,
  0-based upper-left, confidence = the DLC likelihood of
  :mod:`labrig.export.dlc`), a ``MultiCameraPoseEstimation`` with the 3D
  tracks (mm, world frame; confidence 1 where reconstructed) whose
  description carries the tracking parameters as JSON, and a TimeSeries of
  the DLT residuals (px).
"""
from __future__ import annotations

import datetime as _dt
import json
import logging
import os
from pathlib import Path

import numpy as np

from labrig import __version__
from labrig.geometry.dlt import decompose_dlt
from labrig.conventions import PAWS
from labrig.errors import CalibrationError, ConfigError, TrackingError
from labrig.export.dlc import likelihood
from labrig.export.sleap import EDGES
from labrig.store.tracks import TrackingRun

logger = logging.getLogger(__name__)

CONFIDENCE_2D = ("fixed confidence per labrig tracking status (not a network output): 1 measured in this camera "
                 "(detected/corrected/predicted), 0.5 inferred (remapped/interpolated), 0 no position")


def _libs():
    try:
        import ndx_pose
        import pynwb
    except ImportError as exc:
        raise ConfigError("NWB export needs pynwb and ndx-pose: pip install 'labrig[nwb]' "
                          "(pynwb ndx-pose nwbinspector)") from exc
    return pynwb, ndx_pose


def frame_times(reader) -> tuple[float, float, float, str]:
    """(time of row 0 in s since the session start, frame rate (Hz), session start (s since the epoch), how).

    The clock model is linear, so row k's time is ``t0 + k / rate`` exactly
    (NWB's ``starting_time`` and ``rate``; nwbinspector asks for them instead
    of regular timestamps). The session start is the trial's start time, or
    the first frame's time when that is earlier; t0 is computed relative to it
    so the epoch's size costs no precision.
    """
    start = _dt.datetime.fromisoformat(reader.meta.start_time)
    if start.tzinfo is None:
        start = start.replace(tzinfo=_dt.timezone.utc)
    start_s = start.timestamp()
    fit = reader.clock_fit
    if fit.get("valid") and fit.get("gain"):
        gain, phase = float(fit["gain"]), float(fit.get("first_pulse_phase", 0.0))
        first = gain * phase + float(fit["offset"])
        start_s = min(start_s, first)
        how = (f"frame times from the triggerbox clock model (host time of pulse k = gain * (k + "
               f"first_pulse_phase) + offset, gain {gain:.9g} s, residual rms "
               f"{fit.get('residual_rms', float('nan')):.3g} s)")
        return first - start_s, 1.0 / gain, start_s, how
    return 0.0, reader.rate_hz, start_s, f"no triggerbox clock model in this trial: frame times are row / " \
                                         f"{reader.rate_hz:g} Hz"


def _camera_device(ndx_pose, name: str, L: np.ndarray, spec, lens: np.ndarray | None = None) -> object:
    try:
        K, R, t = decompose_dlt(L)
    except CalibrationError:
        K, R, t = np.full((3, 3), np.nan), np.full((3, 3), np.nan), np.full(3, np.nan)
    desc = json.dumps({"dlt_coefficients_L1_L11": [float(v) for v in L],
                       "dlt_convention": "labrig: 0-based pixel centres, upper-left origin, x right, y down",
                       "image_size_wh": [spec.width, spec.height], "side": spec.side, "bayer": spec.bayer,
                       "lens_cx_cy_f_k1_k2_p1_p2": None if lens is None else [float(v) for v in lens],
                       "note": "K, R, t decompose the DLT; the DLT's skew K[0,1] is kept in K; pixels = "
                               "the DLT's, then Brown's distortion (lens row) about cx, cy with scale f"})
    dist = np.zeros(5) if lens is None else np.r_[np.asarray(lens, float)[3:7], 0.0]
    return ndx_pose.CalibratedCamera(name=name, intrinsic_matrix=K, rotation_matrix=R, translation_vector=t,
                                     distortion_coefficients=dist, description=desc,
                                     serial_number=spec.serial or None)


def build_nwbfile(run: TrackingRun, reader, videos: list[Path], *, calibration=None, nwb_dir: Path | None = None,
                  trial_path: str | Path | None = None, source: str = "", species: str = "Mus musculus",
                  sex: str = "U", age: str | None = None, subject_description: str | None = None,
                  lab: str | None = None, institution: str | None = None, experimenter: str | None = None):
    pynwb, ndx_pose = _libs()
    from pynwb.base import TimeSeries
    from pynwb.file import Subject
    from pynwb.image import ImageSeries
    if run.n_frames != reader.n_frames:
        raise TrackingError(f"the run has {run.n_frames} frames but the trial {reader.n_frames}")
    if calibration is None:
        raise TrackingError("the NWB export needs the trial's calibration (labrig calibrate attach)")
    meta = reader.meta
    t0, rate, start_s, how = frame_times(reader)
    when = {"starting_time": t0, "rate": rate}
    if not age:
        logger.warning("NWB: no subject age given (--age, e.g. P90D); DANDI and nwbinspector require it")
    start = _dt.datetime.fromtimestamp(start_s, tz=_dt.timezone.utc)
    oper = experimenter or meta.operator or None
    nwb = pynwb.NWBFile(
        session_description=f"labrig treadmill trial {meta.trial} ({meta.note or 'no note'}); paw tracking "
                            f"run {run.params.get('run_name', '')} method {run.method}",
        identifier=f"{meta.trial_id}/{run.created}", session_start_time=start, session_id=meta.session,
        experimenter=[oper] if oper else None, lab=lab, institution=institution,
        experiment_description="rodent treadmill locomotion filmed by synchronized cameras (two per side, "
                               "hardware-triggered); 2D and 3D paw tracks from labrig",
        keywords=["locomotion", "treadmill", "gait", "paw tracking", "pose estimation", "multi-camera"],
        notes=f"exported by labrig {__version__} from {source or trial_path}; {how}",
        source_script=f"labrig {__version__} (labrig export --format nwb)",
        source_script_file_name=str(trial_path) if trial_path else None)
    nwb.subject = Subject(subject_id=meta.subject, species=species, sex=sex, age=age,
                          description=subject_description or f"labrig subject {meta.subject}")
    lens = getattr(calibration, "distortion", None)
    cams = [_camera_device(ndx_pose, spec.name, L, spec, None if lens is None else lens[c])
            for c, (spec, L) in enumerate(zip(reader.cameras, calibration.coefs))]
    for cam in cams:
        nwb.add_device(cam)
    rel = [os.path.relpath(v, nwb_dir) if nwb_dir is not None else str(v) for v in videos]
    image_series = []
    for spec, cam, video in zip(reader.cameras, cams, rel):
        image_series.append(ImageSeries(
            name=f"video_{spec.name}", description=f"camera {spec.name} frames (plain video of the trial's "
            f"stored frames; video frame k = trial row k, missing rows black); {how}",
            external_file=[video], format="external", starting_frame=[0],
            device=cam, **when,
            unit="n.a.", dimension=[spec.width, spec.height], num_samples=reader.n_frames))
        nwb.add_acquisition(image_series[-1])
    behavior = nwb.create_processing_module(name="behavior", description="labrig paw tracking (2D per camera, 3D)")
    skeleton = ndx_pose.Skeleton(name="paws", nodes=list(PAWS),
                                 edges=np.array([[PAWS.index(a), PAWS.index(b)] for a, b in EDGES], dtype="uint8"),
                                 subject=nwb.subject)
    behavior.add(ndx_pose.Skeletons(skeletons=[skeleton]))
    per_camera = []
    for c, (spec, cam, video) in enumerate(zip(reader.cameras, cams, image_series)):
        xy = run.xy[:, c].astype(np.float64)
        lk = likelihood(run.status[:, c], xy)
        series = []
        for p, paw in enumerate(PAWS):
            s = ndx_pose.PoseEstimationSeries(
                name=paw, description=f"{paw} in camera {spec.name}; {how}", data=xy[:, p], unit="pixels",
                reference_frame=f"(0, 0) is the centre of the upper-left pixel of camera {spec.name}'s image; "
                                "x right, y down", confidence=lk[:, p], confidence_definition=CONFIDENCE_2D,
                **when)
            series.append(s)
        pe = ndx_pose.PoseEstimation(
            name=f"pose_{spec.name}", pose_estimation_series=series, description=f"2D paw positions in camera "
            f"{spec.name} ({spec.side} side)", source_video=video, device=cam, scorer=run.method,
            source_software="labrig", source_software_version=run.labrig_version or __version__, skeleton=skeleton)
        behavior.add(pe)
        per_camera.append(pe)
    xyz = run.xyz.astype(np.float64)
    lens_note = " (pixels undistorted by the lens model first)" if lens is not None else ""
    series3 = [ndx_pose.PoseEstimationSeries(
        name=paw, description=f"{paw} 3D position by DLT from the cameras that saw it{lens_note}; {how}", data=xyz[:, p],
        unit="millimeters", reference_frame="calibration world frame: X along the treadmill in the running direction, "
                                   "Y across the belt towards the animal's left, Z up from the belt",
        confidence=np.isfinite(xyz[:, p, 0]).astype(float),
        confidence_definition="1 where reconstructed, 0 where not (NaN position)", **when)
        for p, paw in enumerate(PAWS)]
    params = json.dumps({"method": run.method, "params": run.params, "created": run.created,
                         "labrig_version": run.labrig_version}, default=str)
    behavior.add(ndx_pose.MultiCameraPoseEstimation(
        name="pose_3d", pose_estimation_series=series3, pose_estimations=per_camera,
        description=f"3D paw tracks; tracking parameters (JSON): {params}", scorer=run.method,
        source_software="labrig", source_software_version=run.labrig_version or __version__, skeleton=skeleton))
    behavior.add(TimeSeries(name="dlt_residual", data=run.residual.astype(np.float64), unit="pixels",
                            **when, description="DLT residual sqrt(SSE / (2n - 3)) over the n cameras "
                            f"used, per frame and paw (columns {', '.join(PAWS)}); NaN = not reconstructed"))
    return nwb


def write_nwb(run: TrackingRun, reader, videos: list[Path], path: str | Path, **options) -> list[Path]:
    """Write *run* of the trial open in *reader* as an NWB file at *path*; returns [path]."""
    pynwb, _ = _libs()
    path = Path(path)
    nwb = build_nwbfile(run, reader, videos, nwb_dir=path.parent, **options)
    tmp = path.with_name(path.stem + ".partial.nwb")
    with pynwb.NWBHDF5IO(str(tmp), mode="w") as io:
        io.write(nwb)
    os.replace(tmp, path)
    logger.info("wrote %s", path)
    return [path]
