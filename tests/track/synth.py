"""A tiny synthetic rig for the tracker's tests: pink spheres (paws) stepping on a green belt.

Independent of labrig.sim, so the tracker can be tested on its own: four
pinhole cameras (two per side), exact DLT from their matrices, a periodic
gait (stance: the tip slides back at belt speed on Z = 0; swing: forward and
up), truth = each paw sphere's lowest point, its tip (as labrig.sim's truth).
"""
from __future__ import annotations

import cv2
import numpy as np

from labrig.geometry.dlt import dlt_from_camera_matrix, project
from labrig.geometry.calibration import RigCalibration
from labrig.conventions import PAWS

PINK = (235, 110, 170)
GREEN = (70, 190, 60)


def _look_at(eye, target, up=(0, 0, 1)):
    z = np.asarray(target, float) - eye; z /= np.linalg.norm(z)
    x = np.cross(z, up); x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.vstack([x, y, z])
    return R, -R @ eye


class SynthRig:
    def __init__(self, n_frames=80, size=(480, 200), seed=0, radius=4.0, stride=40.0, period=40,
                 offsets=(0.0, 0.5, 0.5, 0.0), noise=4.0, paw=PINK, belt=GREEN):
        self.n_frames, self.size, self.seed, self.radius, self.noise = n_frames, size, seed, radius, noise
        self.paw, self.belt = tuple(paw), tuple(belt)
        W, H = size
        f = 500.0
        K = np.array([[f, 0, W / 2], [0, f, H / 2], [0, 0, 1]])
        eyes = [(-50, -260, 40), (50, -260, 40), (50, 260, 40), (-50, 260, 40)]
        self.camera_names = ["cam1", "cam2", "cam3", "cam4"]
        self.sides = ["right", "right", "left", "left"]
        self.P = []
        for e in eyes:
            R, t = _look_at(np.array(e, float), np.array([0.0, 0, 8]))
            self.P.append(K @ np.hstack([R, t[:, None]]))
        coefs = np.array([dlt_from_camera_matrix(P) for P in self.P])
        self.calibration = RigCalibration(coefs, self.camera_names, size, source="synthetic test rig")
        t = np.arange(n_frames)
        base_x = np.array([25.0, -25.0, 25.0, -25.0])
        ys = np.array([-12.0, -12.0, 12.0, 12.0])
        self.xyz = np.zeros((n_frames, 4, 3))
        duty = 0.6
        for p in range(4):
            ph = (t / period + offsets[p]) % 1.0
            st = ph < duty
            x = np.where(st, stride / 2 - stride * ph / duty, -stride / 2 + stride * (ph - duty) / (1 - duty))
            z = np.where(st, 0.0, 8.0 * np.sin(np.pi * (ph - duty) / (1 - duty)))
            self.xyz[:, p] = np.column_stack([base_x[p] + x, np.full(n_frames, ys[p]), z])
        self.xyz[..., 2] += radius                     # sphere centres
        self.centres = self.xyz.copy()
        self.xyz = self.centres - [0.0, 0.0, radius]   # truth: the paw tip, the sphere's lowest point
        self.uv = project(coefs, self.xyz)            # (F, P, C, 2)
        self.uv = np.transpose(self.uv, (0, 2, 1, 3))  # (F, C, P, 2)

    def render_rgb(self, c, f):
        W, H = self.size
        rng = np.random.default_rng((self.seed, c, f))
        img = np.empty((H, W, 3), np.uint8); img[:] = self.belt
        side = self.sides[c]
        L = self.calibration.coefs[c]
        for p, paw in enumerate(PAWS):
            if not paw.endswith(side):
                continue
            cu, cv = project(L, self.centres[f, p])
            tu, tv = project(L, self.xyz[f, p])
            r = max(2, int(round(tv - cv)))
            cv2.circle(img, (int(round(cu * 4)), int(round(cv * 4))), r * 4, self.paw, -1, cv2.LINE_AA, shift=2)
        if self.noise:
            img = np.clip(img + rng.normal(0, self.noise, img.shape), 0, 255).astype(np.uint8)
        return img

    def init_csv(self, frames=(0,)):
        rows = ["camera,paw,frame,x,y"]
        for f in frames:
            for c in range(4):
                for p, paw in enumerate(PAWS):
                    if paw.endswith(self.sides[c]):
                        x, y = self.uv[f, c, p]
                        rows.append(f"{c + 1},{paw},{f},{x:.2f},{y:.2f}")
        return "\n".join(rows) + "\n"
