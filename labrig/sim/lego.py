"""The Lego calibration object: 25 ball markers on 1x1 brick columns of a baseplate.

Why this module exists: calibration (labrig.calibrate) is measured against a
known object, as in the paper (Fig. 2e: a custom Lego object with 25 markers).
Standard Lego geometry: 8.0 mm stud pitch, 9.6 mm brick height, 3.2 mm plate,
1.7 mm studs. The object is a 25 x 11 stud baseplate lying on the belt with 25
single-stud columns of 0-4 bricks (one per stud position along X); each column
carries a 5 mm light-yellow ball on its top stud. Depths and heights were
chosen by checking every line of sight (:meth:`LegoObject.fully_visible`) so
that every ball is entirely visible from all four rig cameras; the markers
span five heights and eleven depths, which keeps the DLT well conditioned.

The shipped object file labrig/data/lego_object.csv (header ``x,y,z``, mm,
marker-id order) is this module's :func:`marker_points`; a test keeps the two
identical.
"""
from __future__ import annotations

import csv
from pathlib import Path

import cv2
import numpy as np

from labrig.sim.geometry import Camera, ellipsoid_conics
from labrig.sim.scene import fill_conic

STUD = 8.0
BRICK = 9.6
PLATE = 3.2
STUD_HEIGHT = 1.7
BALL_RADIUS = 2.5
PLATE_X, PLATE_Y = (-100.0, 100.0), (-44.0, 44.0)

# Marker columns in marker-id order: (x, y) stud centre in mm and the bricks under the ball.
# One column per stud position along X (8 mm apart), depths in 11 lanes across the belt, heights
# 0-4 bricks; found by a seeded search that kept every ball's whole outline visible from all four
# default cameras (LegoObject.fully_visible), and fixed here as data.
COLUMNS = (
    (-96.0, 16.0, 3), (-88.0, 8.0, 1), (-80.0, -32.0, 3), (-72.0, -24.0, 1), (-64.0, 32.0, 4),
    (-56.0, 32.0, 3), (-48.0, 32.0, 1), (-40.0, 32.0, 1), (-32.0, -40.0, 0), (-24.0, -40.0, 0),
    (-16.0, 0.0, 0), (-8.0, -8.0, 0), (0.0, -8.0, 2), (8.0, -8.0, 4), (16.0, -8.0, 1),
    (24.0, -8.0, 2), (32.0, 40.0, 1), (40.0, -16.0, 1), (48.0, 32.0, 0), (56.0, 0.0, 0),
    (64.0, -8.0, 0), (72.0, -40.0, 1), (80.0, -40.0, 2), (88.0, 24.0, 0), (96.0, -32.0, 1),
)
COLUMN_COLOURS = ((200, 30, 30), (30, 80, 180), (240, 200, 30), (240, 240, 240), (40, 140, 60))
PLATE_COLOUR = (150, 155, 160)
BALL_COLOUR = (255, 246, 196)

DATA_FILE = Path(__file__).resolve().parent.parent / "data" / "lego_object.csv"


def _columns():
    """[(x, y, n_bricks)] in marker-id order."""
    return list(COLUMNS)


def marker_points(ball_radius: float = BALL_RADIUS) -> np.ndarray:
    """(25, 3) marker centres in mm (world frame: the object lies on the belt at the origin);
    a ball sits 0.8 mm deep on its top stud."""
    pts = [(x, y, PLATE + n * BRICK + STUD_HEIGHT + ball_radius - 0.8) for x, y, n in _columns()]
    return np.array(pts, float)


def write_object_csv(path: str | Path, points: np.ndarray | None = None) -> None:
    pts = marker_points() if points is None else np.asarray(points, float)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["x", "y", "z"])
        for p in pts:
            w.writerow([f"{v:.3f}" for v in p])


def read_object_csv(path: str | Path) -> np.ndarray:
    """(M, 3) points from an object file (one header row, then x,y,z per marker)."""
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
        pts = np.array([[float(v) for v in r[:3]] for r in rows[1:] if r], float)
    except (OSError, ValueError, IndexError) as exc:
        raise ValueError(f"cannot read calibration object file {path}: {exc}") from exc
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"calibration object file {path} must hold x,y,z rows")
    return pts


class LegoObject:
    """Boxes (baseplate, columns) and balls of the calibration object, with occlusion and drawing."""

    def __init__(self, ball_radius: float = BALL_RADIUS, ball_colour=BALL_COLOUR,
                 column_colours=COLUMN_COLOURS, plate_colour=PLATE_COLOUR, light=None, ambient: float = 0.35):
        """The default object, or a variant with another ball size and other colours
        (labrig.sim.lego_scenes). light: None (the default's fixed face shading) or a
        unit vector towards the light (Lambertian faces, ``ambient`` the unlit share)."""
        cols = _columns()
        self.balls = marker_points(ball_radius)
        self.light = None if light is None else np.asarray(light, float) / np.linalg.norm(light)
        self.ambient = float(ambient)
        self.ball_radius = float(ball_radius)
        self.ball_colour = tuple(ball_colour)
        boxes = [((PLATE_X[0], PLATE_Y[0], 0.0), (PLATE_X[1], PLATE_Y[1], PLATE), tuple(plate_colour))]
        for i, (x, y, n) in enumerate(cols):
            lo = (x - STUD / 2, y - STUD / 2, PLATE)
            hi = (x + STUD / 2, y + STUD / 2, PLATE + n * BRICK)
            boxes.append((lo, hi, tuple(column_colours[i % len(column_colours)])))
        self.box_lo = np.array([b[0] for b in boxes])
        self.box_hi = np.array([b[1] for b in boxes])
        self.box_colour = [b[2] for b in boxes]
        self.n_bricks = np.array([n for _, _, n in cols])

    # ---- occlusion ---------------------------------------------------------------------------
    def _blocked(self, cam: Camera, start: np.ndarray, skip_box: np.ndarray, skip_ball: np.ndarray) -> np.ndarray:
        """(N,) bool: is the segment from start (N, 3) to the camera centre blocked?"""
        C = cam.centre
        d = C - start                                                   # (N, 3), parameter s in (0, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (self.box_lo[None] - start[:, None]) / d[:, None]      # (N, B, 3)
            t2 = (self.box_hi[None] - start[:, None]) / d[:, None]
        tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
        hit_box = (tmax >= np.maximum(tmin, 1e-6)) & (tmin <= 1.0)
        hit_box[np.arange(len(start)), skip_box] = False
        oc = start[:, None] - self.balls[None]                          # (N, M, 3)
        a = np.sum(d * d, -1)[:, None]
        b = 2 * np.sum(oc * d[:, None], -1)
        cc = np.sum(oc * oc, -1) - self.ball_radius ** 2
        disc = b * b - 4 * a * cc
        s = (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a)
        hit_ball = (disc > 0) & (s > 1e-6) & (s <= 1.0)
        hit_ball[np.arange(len(start)), skip_ball] = False
        return hit_box.any(1) | hit_ball.any(1)

    def visible(self, cam: Camera) -> np.ndarray:
        """(25,) bool: marker centre inside the image and its ray to the camera unobstructed."""
        idx = np.arange(len(self.balls))
        uv = cam.project(self.balls)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
        return inside & ~self._blocked(cam, self.balls, idx + 1, idx)

    def fully_visible(self, cam: Camera, n_rim: int = 12) -> np.ndarray:
        """(25,) bool: the whole ball (its rim as seen from the camera) is unobstructed."""
        ok = self.visible(cam)
        for k in range(n_rim):
            a = 2 * np.pi * k / n_rim
            v = cam.centre - self.balls
            v /= np.linalg.norm(v, axis=1, keepdims=True)
            e1 = np.cross(v, [0.0, 0.0, 1.0]); e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
            e2 = np.cross(v, e1)
            rim = self.balls + 0.98 * self.ball_radius * (np.cos(a) * e1 + np.sin(a) * e2)
            idx = np.arange(len(self.balls))
            ok &= ~self._blocked(cam, rim, idx + 1, idx)
        return ok

    # ---- drawing -----------------------------------------------------------------------------
    def paint_order(self, cam: Camera) -> list[tuple[str, int]]:
        """[(kind "box" | "ball", index)] far to near, the baseplate first (painter's algorithm)."""
        C = cam.centre
        items = []
        for b in range(len(self.box_lo)):
            centre = 0.5 * (self.box_lo[b] + self.box_hi[b])
            items.append((np.linalg.norm((centre - C)[:2]), "box", b))
        for m in range(len(self.balls)):
            items.append((np.linalg.norm((self.balls[m] - C)[:2]) - 1e-3, "ball", m))
        items.sort(key=lambda it: -it[0])
        # The baseplate is under everything: paint it first.
        items = [it for it in items if it[1] == "box" and it[2] == 0] + \
                [it for it in items if not (it[1] == "box" and it[2] == 0)]
        return [(kind, i) for _, kind, i in items]

    def draw(self, img: np.ndarray, cam: Camera) -> None:
        """Paint the object into img (H, W, 3) u8: boxes face by face, balls as exact sphere outlines."""
        for kind, i in self.paint_order(cam):
            if kind == "box":
                self._draw_box(img, cam, i)
            else:
                fill_conic(img, ellipsoid_conics(cam.P, self.balls[i], np.eye(3) * self.ball_radius),
                           self.ball_colour, shade=(0.78, 0.22))

    def _draw_box(self, img, cam: Camera, b: int) -> None:
        lo, hi = self.box_lo[b], self.box_hi[b]
        if hi[2] - lo[2] <= 0:
            return
        col = np.array(self.box_colour[b], float)
        C = cam.centre
        faces = []
        for axis in range(3):
            for sgn, val in ((-1, lo[axis]), (1, hi[axis])):
                if (C[axis] - val) * sgn <= 0:
                    continue                                            # face turned away
                o = [(axis + 1) % 3, (axis + 2) % 3]
                quad = []
                for a0, a1 in ((0, 0), (1, 0), (1, 1), (0, 1)):
                    p = np.empty(3)
                    p[axis] = val
                    p[o[0]] = (lo, hi)[a0][o[0]]
                    p[o[1]] = (lo, hi)[a1][o[1]]
                    quad.append(p)
                if self.light is None:
                    light = 1.0 if axis == 2 else (0.72 if axis == 1 else 0.6)
                else:
                    light = self.ambient + (1 - self.ambient) * max(0.0, sgn * float(self.light[axis]))
                faces.append((np.array(quad), light))
        for quad, light in faces:
            uv = cam.project(quad, distort=False)
            cv2.fillConvexPoly(img, np.rint(uv * 16).astype(np.int32), tuple(int(v) for v in col * light),
                               lineType=cv2.LINE_AA, shift=4)
        self._draw_studs(img, cam, lo, hi, col)

    def _draw_studs(self, img, cam, lo, hi, col) -> None:
        xs = np.arange(lo[0] + STUD / 2, hi[0], STUD)
        ys = np.arange(lo[1] + STUD / 2, hi[1], STUD)
        gx, gy = np.meshgrid(xs, ys)
        top = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, hi[2] + STUD_HEIGHT / 2)], -1)
        axes = np.diag([2.4, 2.4, STUD_HEIGHT / 2])
        conics = ellipsoid_conics(cam.P, top, np.broadcast_to(axes, (len(top), 3, 3)))
        c = tuple(int(v) for v in np.clip(col * 1.12 + 8, 0, 255))
        for Cq in conics:
            fill_conic(img, Cq, c, shade=(0.85, 0.15))
