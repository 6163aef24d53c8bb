"""Write a simulated trial to disk: trial file, ground truth, calibration images, image folders/videos.

Why this module exists: ``labrig sim -o DIR`` (and anyone wanting files rather
than the SimRig API) gets one folder holding everything a real session would
produce plus the truth to score it with:

    DIR/trial.h5                  the trial (labrig.store.trial.TrialWriter), exact DLT attached
    DIR/truth.npz                 GroundTruth (xyz, uv, visible, events, stance, belt speed)
    DIR/events.csv                frame,kind,camera,paws,n_frames (one row per event episode)
    DIR/truth_points.csv          per frame: paw X,Y,Z and per camera u,v,visible
    DIR/calibration/cam1.png ...  Bayer calibration images (grey PNG, the sensor mosaic)
    DIR/calibration/lego_object.csv   the object file (x,y,z header, mm, marker-id order)
    DIR/calibration/markers.csv   camera,marker,x,y true marker pixel centres (+ visible)
    DIR/calibration/calibration.json  the exact RigCalibration
    DIR/images/cam1/frame_000000.png ...  (--images) Bayer mosaics, for `labrig import --bayer`
    DIR/video/cam1.avi ...        (--video) MJPG colour video (debayered), for `labrig import`
"""
from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from labrig.errors import ConfigError, TrialFileError
from labrig.sim import lego
from labrig.sim.rig import SimRig

STORE_CHOICES = ("raw", "rgb", "both")


def _debayer(raw: np.ndarray, pattern: str) -> np.ndarray:
    from labrig.bayer import debayer      # the one place the OpenCV Bayer-code trap is handled
    return debayer(raw, pattern)


def write_calibration(rig: SimRig, folder: Path) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for c, name in enumerate(rig.camera_names):
        p = folder / f"{name}.png"
        if not cv2.imwrite(str(p), rig.render_calibration(c)):
            raise TrialFileError(f"cannot write {p}")
        paths[name] = p
    lego.write_object_csv(folder / "lego_object.csv", rig.lego_points)
    with open(folder / "markers.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["camera", "marker", "x", "y", "visible"])
        for c, name in enumerate(rig.camera_names):
            for m in range(len(rig.lego_points)):
                x, y = rig.marker_uv[c, m]
                w.writerow([name, m + 1, f"{x:.3f}", f"{y:.3f}", int(rig.marker_visible[c, m])])
    (folder / "calibration.json").write_text(rig.calibration.to_json())
    return paths


def export_trial(rig: SimRig, out: str | Path, *, trial: bool = True, store: str = "raw", images: bool = False,
                 video: bool = False, progress: Callable[[int, int], None] | None = None) -> dict:
    """Render every frame of every camera of ``rig`` into ``out`` (see module docstring). Returns paths."""
    if store not in STORE_CHOICES:
        raise ConfigError(f"store must be one of {', '.join(STORE_CHOICES)}, got {store!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    result: dict = {"dir": out}
    truth = rig.truth
    truth.save_npz(out / "truth.npz")
    truth.write_events_csv(out / "events.csv")
    truth.write_points_csv(out / "truth_points.csv")
    result["calibration"] = write_calibration(rig, out / "calibration")

    writer = None
    if trial:
        from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter
        specs = [CameraSpec(name=n, width=rig.width, height=rig.height, bayer=rig.bayer, side=s, serial=f"SIM{c + 1}")
                 for c, (n, s) in enumerate(zip(rig.camera_names, rig.sides))]
        meta = TrialMeta(subject="simmouse", session=f"seed{rig.seed}", trial="001", rig="sim",
                         note=f"labrig sim seed={rig.seed}")
        writer = TrialWriter.create(out / "trial.h5", cameras=specs, n_frames=rig.n_frames, rate_hz=rig.rate_hz,
                                    meta=meta, store_rgb=store in ("rgb", "both"),
                                    store_raw=store in ("raw", "both"),
                                    rig_config={"simulated": True, "seed": rig.seed, "noise": rig.noise,
                                                "motion_blur": rig.motion_blur, "distortion": rig.distortion,
                                                # each camera's exposure, where labrig.acquire's recorder stores
                                                # it (the rig config's cameras), matching the rendered blur
                                                "cameras": [{"name": n, "exposure_us": rig.exposure_us}
                                                            for n in rig.camera_names]},
                                    calibration=rig.calibration)
        result["trial"] = out / "trial.h5"
    img_dirs, videos = [], []
    if images:
        for n in rig.camera_names:
            d = out / "images" / n
            d.mkdir(parents=True, exist_ok=True)
            img_dirs.append(d)
        result["images"] = img_dirs
    if video:
        (out / "video").mkdir(exist_ok=True)
        for n in rig.camera_names:
            p = out / "video" / f"{n}.avi"
            vw = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"MJPG"), rig.rate_hz, (rig.width, rig.height))
            if not vw.isOpened():
                raise TrialFileError(f"OpenCV cannot open a MJPG video writer for {p}")
            videos.append(vw)
        result["video"] = [out / "video" / f"{n}.avi" for n in rig.camera_names]
    total = rig.n_frames * len(rig.cameras)
    done = 0
    t0 = time.time()
    complete = False
    try:
        for f in range(rig.n_frames):
            for c in range(len(rig.cameras)):
                raw = rig.render_bayer(c, f)
                rgb = _debayer(raw, rig.bayer) if (video or (writer and store != "raw")) else None
                if writer is not None:
                    writer.write_frame(c, f, raw=raw if store != "rgb" else None, rgb=rgb if store != "raw" else None,
                                       counter=f, pulse=f, cam_timestamp=f / rig.rate_hz, host_time=t0 + f / rig.rate_hz)
                if images:
                    p = img_dirs[c] / f"frame_{f:06d}.png"
                    if not cv2.imwrite(str(p), raw, [cv2.IMWRITE_PNG_COMPRESSION, 1]):
                        raise TrialFileError(f"cannot write {p}")
                if video:
                    videos[c].write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
                done += 1
                if progress is not None:
                    progress(done, total)
        complete = True
    finally:
        for vw in videos:
            vw.release()
        if writer is not None:
            if complete:
                writer.set_summary({"simulated": True, "events": truth.event_counts()})
            result["trial"] = writer.close(complete=complete, reason="" if complete else "labrig sim interrupted")
    return result
