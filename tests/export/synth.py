"""Synthetic rig, gait and tracking runs for the export and batch tests (no tracker needed).

Four pinhole cameras (two per side) looking at the belt, a walking gait with
known stance phases, and a TrackingRun built from the exact projections with
some cells lost / remapped / missing, its 3D points reconstructed by DLT from
exactly the 2D points it carries.
"""
from __future__ import annotations

import numpy as np

from labrig.geometry.dlt import dlt_from_camera_matrix, project, reconstruct
from labrig.geometry.calibration import RigCalibration
from labrig.conventions import DEFAULT_CAMERA_NAMES, DEFAULT_CAMERA_SIDES, PAWS
from labrig.store.tracks import STATUS, TrackingRun
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter

W, H = 256, 96
RATE = 250.0


def _camera(centre, target=(0.0, 0.0, 5.0), f=300.0):
    c = np.asarray(centre, float)
    z = np.asarray(target, float) - c
    z /= np.linalg.norm(z)
    x = np.cross(z, (0.0, 0.0, 1.0))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    K = np.array([[f, 0, W / 2], [0, f, H / 2], [0, 0, 1.0]])
    return dlt_from_camera_matrix(K @ np.hstack([R, (-R @ c)[:, None]]))


def calibration() -> RigCalibration:
    centres = [(-120, -260, 40), (120, -260, 40), (120, 260, 40), (-120, 260, 40)]
    return RigCalibration(coefs=np.stack([_camera(c) for c in centres]),
                          camera_names=list(DEFAULT_CAMERA_NAMES), image_size=(W, H))


def gait(n_frames: int, period: int = 50, duty: float = 0.6, speed: float = 300.0):
    """(xyz (F, P, 3) mm, stance (F, P) bool): stance paws move at -speed on the belt, swing paws arc forward."""
    f = np.arange(n_frames)
    offsets = np.array([0.75, 0.5, 0.25, 0.0])
    girdle = np.array([20.0, -15.0, 20.0, -15.0])
    lateral = np.array([-9.0, -11.0, 9.0, 11.0])
    A = speed * duty * period / RATE / 2                       # half the stance excursion (mm)
    xyz = np.zeros((n_frames, 4, 3))
    phi = (f[:, None] / period + offsets[None]) % 1.0
    stance = phi < duty
    s_st = phi / duty                                          # 0..1 through stance
    s_sw = (phi - duty) / (1 - duty)                           # 0..1 through swing
    mj = 10 * s_sw ** 3 - 15 * s_sw ** 4 + 6 * s_sw ** 5
    xyz[..., 0] = girdle + np.where(stance, A - 2 * A * s_st, -A + 2 * A * mj)
    xyz[..., 1] = lateral
    xyz[..., 2] = 1.5 + np.where(stance, 0.0, 7.0 * np.sin(np.pi * np.clip(s_sw, 0, 1)))
    return xyz, stance


def tracking_run(n_frames: int = 60, rng=None, calib: RigCalibration | None = None) -> TrackingRun:
    """A run whose 2D points are exact projections, with lost, remapped and missing cells."""
    rng = np.random.default_rng(0) if rng is None else rng
    calib = calib or calibration()
    xyz_true, _ = gait(n_frames)
    uv = project(calib.coefs, xyz_true).transpose(0, 2, 1, 3)  # (F, C, P, 2)
    uv = uv + rng.normal(0, 0.3, uv.shape)
    status = np.full(uv.shape[:3], STATUS["detected"], np.uint8)
    for c, side in enumerate(DEFAULT_CAMERA_SIDES):
        for p, paw in enumerate(PAWS):
            if not paw.endswith(side):
                status[:, c, p] = STATUS["remapped"]
    status[5:9, 0, 0] = STATUS["predicted"]      # (slices past the end of a short run are no-ops)
    status[3:4, 1, 1] = STATUS["corrected"]
    status[10:14, 2, 2] = STATUS["lost"]
    status[20:21, 3, :] = STATUS["missing_frame"]
    xy = uv.astype(np.float32)
    xy[np.isin(status, (STATUS["lost"], STATUS["missing_frame"]))] = np.nan
    score = rng.uniform(0, 1, status.shape).astype(np.float32)
    score[np.isnan(xy[..., 0])] = np.nan
    xyz, residual, reproj = reconstruct(calib.coefs, xy.transpose(0, 2, 1, 3))   # (F, P, C, 2) in
    return TrackingRun(xy=xy, status=status, score=score, xyz=xyz, residual=residual, reproj=reproj,
                       events=[{"frame": 7, "camera": 0, "kind": "collision_II", "paws": [0, 1], "detail": ""}],
                       method="full", camera_names=list(calib.camera_names), labrig_version="test")


def frame_rgb(cam: int, frame: int) -> np.ndarray:
    img = np.full((H, W, 3), 40 + 10 * cam, np.uint8)
    img[:, (frame * 3) % W] = 200                               # a moving line: frames differ
    return img


def make_trial(path, n_frames: int = 30, calib: RigCalibration | None = None, missing=((3, 20),),
               session: str = "s1", trial: str = "t1", clock: dict | None = None):
    """A small complete trial file with calibration; *missing* (cam, frame) pairs marked as gaps.

    *clock*: a triggerbox clock fit to store (gain, offset, first_pulse_phase; valid).
    """
    calib = calib or calibration()
    cams = [CameraSpec(n, W, H, bayer=None, side=s) for n, s in zip(calib.camera_names, DEFAULT_CAMERA_SIDES)]
    w = TrialWriter.create(path, cameras=cams, n_frames=n_frames, rate_hz=RATE,
                           meta=TrialMeta(subject="m1", session=session, trial=trial, rig="sim"),
                           calibration=calib, check_disk=False)
    gaps = set(missing)
    for f in range(n_frames):
        for c in range(len(cams)):
            if (c, f) in gaps:
                w.mark_missing(c, f)
            else:
                w.write_frame(c, f, rgb=frame_rgb(c, f), pulse=f)
    if clock is not None:
        w.set_clock(np.zeros((0, 4)), {"valid": True, **clock})
    return w.close()
