"""Varied renders of the Lego calibration object, for tuning and validating marker finding.

Why this module exists: a marker finder tuned on the one object the demo
renders (5 mm light-yellow balls on coloured columns, even light) fails on
objects it has not seen (issue 15: white balls on light-grey columns). A
:class:`LegoScene` draws the same 25-marker layout with a random ball size
and colour, column and plate colours, light from one side (Lambertian balls
and faces), the cameras' distance and zoom, the object's pose on the belt
(yaw and shift, expressed by moving the cameras: the object file stays the
object's own frame), a busy background, blur, sensor noise and, optionally,
the simulator's radial lens distortion.

Families: :func:`random_scene` draws from one distribution; seeds below
``HELD_OUT_FROM`` are for tuning, seeds from it on are held out and only
used for validation (benchmarks/bench_calibrate.py reports on those).

Truth per camera: :meth:`LegoScene.truth` gives the exact pixel centre of
every marker (distortion included), whether its centre and its whole rim
are unobstructed and inside the image, and its apparent diameter.
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from labrig.sim import lego
from labrig.sim.geometry import DEFAULT_POSES, PIXELS_PER_MM, TARGET, Camera, look_at, undistort_maps

HELD_OUT_FROM = 2000
"""random_scene(seed): seeds < 2000 tune (1-21, 1000-1001, 1284 and 1735 were looked at), seeds >= 2000
are held out: used only by the benchmark, never looked at while tuning."""

BALL_COLOURS = {"white": (250, 250, 248), "yellow": (245, 215, 60), "red": (205, 35, 35),
                "light-yellow": (255, 246, 196), "blue": (40, 90, 210), "black": (30, 30, 32)}
BRICK_COLOURS = ((200, 30, 30), (30, 80, 180), (240, 200, 30), (240, 240, 240), (40, 140, 60),
                 (200, 200, 205), (160, 165, 170), (25, 25, 28), (230, 120, 30))
LIGHT_GREY = (200, 200, 205)


@dataclasses.dataclass(frozen=True)
class LegoScene:
    ball_diameter: float = 5.0                     # mm
    ball_colour: tuple = BALL_COLOURS["white"]
    column_colours: tuple = (LIGHT_GREY,)
    plate_colour: tuple = (160, 165, 170)
    light: tuple = (-0.5, -0.3, 0.8)               # towards the light, world frame
    ambient: float = 0.3
    distance_scale: float = 1.0                    # camera distance / the rig's
    zoom: float = 1.0                              # focal length / the rig's at that distance
    yaw_deg: float = 0.0                           # object yaw on the belt
    shift: tuple = (0.0, 0.0)                      # object shift on the belt, mm
    blur_px: float = 0.6                           # Gaussian sigma
    noise: float = 2.0                             # grey levels
    clutter: int = 40                              # background shapes
    distortion: bool = False
    width: int = 2048
    height: int = 700
    seed: int = 0

    @property
    def object_points(self) -> np.ndarray:
        return lego.marker_points(self.ball_diameter / 2.0)

    def cameras(self) -> list[Camera]:
        """The four rig cameras at this distance and zoom, in the object's frame."""
        a = np.radians(self.yaw_deg)
        Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])
        s = np.array([self.shift[0], self.shift[1], 0.0])
        cams = []
        for i, (az, el, dist) in enumerate(DEFAULT_POSES):
            side = "right" if i < 2 else "left"
            sign = -1.0 if side == "right" else 1.0
            d = dist * self.distance_scale
            az_r, el_r = np.radians(az), np.radians(el)
            centre = np.array(TARGET) + d * np.array(
                [np.sin(az_r) * np.cos(el_r), sign * np.cos(az_r) * np.cos(el_r), np.sin(el_r)])
            R, t = look_at(centre, TARGET)
            # object frame -> world: X_w = Rz X_o + s, so x_c = R (Rz X_o + s) + t
            R, t = R @ Rz, R @ s + t
            f = PIXELS_PER_MM * dist * self.zoom * self.width / 2048.0
            K = np.array([[f, 0.0, self.width / 2.0 - 0.5 + 12.0 * (i - 1.5)],
                          [0.0, f, self.height * 0.47], [0.0, 0.0, 1.0]])
            k1 = (-0.04 if i % 2 == 0 else 0.03) if self.distortion else 0.0
            cams.append(Camera(f"cam{i + 1}", side, K, R, t, self.width, self.height, k1))
        return cams

    def object(self) -> lego.LegoObject:
        return lego.LegoObject(self.ball_diameter / 2.0, self.ball_colour, self.column_colours,
                               self.plate_colour, light=self.light, ambient=self.ambient)

    # ---- rendering -----------------------------------------------------------------------
    def render(self, c: int) -> np.ndarray:
        """(H, W, 3) u8 RGB image of camera c."""
        cam = self.cameras()[c]
        rng = np.random.default_rng([self.seed, c])
        img = _background(rng, self.width, self.height, self.clutter)
        obj = self.object()
        for kind, i in obj.paint_order(cam):
            if kind == "box":
                obj._draw_box(img, cam, i)
            else:
                _draw_lit_ball(img, cam, obj.balls[i], obj.ball_radius, self.ball_colour,
                               obj.light, self.ambient)
        if cam.k1:
            mx, my = undistort_maps(cam)
            img = cv2.remap(img, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if self.blur_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.blur_px)
        noisy = img.astype(np.float32) + rng.normal(0.0, self.noise, img.shape).astype(np.float32)
        return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)

    def truth(self, c: int) -> dict:
        """uv (M, 2) px, visible (M,) centre seen, full (M,) whole ball seen, diameter_px (M,)."""
        cam = self.cameras()[c]
        obj = self.object()
        uv = cam.project(obj.balls)
        vis = obj.visible(cam)
        full = obj.fully_visible(cam)
        r = obj.ball_radius
        inside = ((uv[:, 0] >= r) & (uv[:, 0] < cam.width - r) & (uv[:, 1] >= r) & (uv[:, 1] < cam.height - r))
        diam = 2.0 * cam.K[0, 0] * r / cam.depth(obj.balls)
        return {"uv": uv, "visible": vis, "full": full & inside, "diameter_px": diam}


def _background(rng, W: int, H: int, clutter: int) -> np.ndarray:
    """A belt-like textured background with random shapes (some bright and round)."""
    base = rng.uniform(40, 140, 3)
    img = np.empty((H, W, 3), np.float32)
    img[:] = base
    tex = cv2.resize(rng.normal(0, 12, (H // 16 + 1, W // 16 + 1)).astype(np.float32), (W, H))
    img += tex[..., None]
    img = np.clip(img, 0, 255).astype(np.uint8)
    for _ in range(clutter):
        col = tuple(int(v) for v in rng.uniform(0, 255, 3))
        x, y = int(rng.uniform(0, W)), int(rng.uniform(0, H))
        kind = rng.integers(3)
        if kind == 0:
            w, h = rng.uniform(10, 200, 2)
            cv2.rectangle(img, (x, y), (int(x + w), int(y + h)), col, -1, cv2.LINE_AA)
        elif kind == 1:
            cv2.line(img, (x, y), (int(x + rng.uniform(-300, 300)), int(y + rng.uniform(-100, 100))),
                     col, int(rng.integers(1, 6)), cv2.LINE_AA)
        else:
            cv2.circle(img, (x, y), int(rng.integers(2, 30)), col, -1, cv2.LINE_AA)
    return img


def _draw_lit_ball(img, cam: Camera, centre, radius: float, colour, light, ambient: float, ss: int = 4) -> None:
    """Paint one sphere, Lambertian-shaded, anti-aliased by ss x ss supersampling (pinhole image)."""
    C = cam.centre
    d = np.linalg.norm(centre - C)
    if d <= radius:
        return
    uv = cam.project(centre[None], distort=False)[0]
    r_px = cam.K[0, 0] * radius / np.sqrt(d * d - radius * radius) * 1.3 + 2
    H, W = img.shape[:2]
    x0, x1 = int(max(0, np.floor(uv[0] - r_px))), int(min(W, np.ceil(uv[0] + r_px) + 1))
    y0, y1 = int(max(0, np.floor(uv[1] - r_px))), int(min(H, np.ceil(uv[1] + r_px) + 1))
    if x0 >= x1 or y0 >= y1:
        return
    off = (np.arange(ss) + 0.5) / ss - 0.5
    xs = (np.arange(x0, x1)[:, None] + off[None]).ravel()
    ys = (np.arange(y0, y1)[:, None] + off[None]).ravel()
    gx, gy = np.meshgrid(xs, ys)
    Kinv = np.linalg.inv(cam.K)
    rays = np.stack([gx, gy, np.ones_like(gx)], -1) @ Kinv.T @ cam.R       # world directions
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    oc = C - centre
    b = rays @ oc
    disc = b * b - (oc @ oc - radius * radius)
    hit = disc > 0
    s = -b - np.sqrt(np.maximum(disc, 0.0))
    n = (C + s[..., None] * rays - centre) / radius
    light = np.asarray(light if light is not None else (0.0, 0.0, 1.0), float)
    light = light / np.linalg.norm(light)
    shade = ambient + (1.0 - ambient) * np.clip(n @ light, 0.0, None)
    col = np.asarray(colour, np.float32)
    hh, ww = y1 - y0, x1 - x0
    rgb = (shade[..., None] * col) * hit[..., None]
    rgb = rgb.reshape(hh, ss, ww, ss, 3).mean(axis=(1, 3))
    cover = hit.reshape(hh, ss, ww, ss).mean(axis=(1, 3))[..., None]
    patch = img[y0:y1, x0:x1].astype(np.float32)
    img[y0:y1, x0:x1] = np.clip(np.rint(patch * (1 - cover) + rgb), 0, 255).astype(np.uint8)


def random_scene(seed: int, distortion: bool = False) -> LegoScene:
    """One draw of the varied objects: seeds < HELD_OUT_FROM tune, the rest validate."""
    rng = np.random.default_rng([15, seed])
    ball = list(BALL_COLOURS)[int(rng.integers(len(BALL_COLOURS)))]
    n_col = int(rng.integers(1, 5))
    cols = tuple(BRICK_COLOURS[int(k)] for k in rng.choice(len(BRICK_COLOURS), n_col, replace=False))
    az = rng.uniform(0, 2 * np.pi)
    el = np.radians(rng.uniform(25, 80))
    light = (float(np.cos(el) * np.cos(az)), float(np.cos(el) * np.sin(az)), float(np.sin(el)))
    return LegoScene(
        ball_diameter=float(np.exp(rng.uniform(np.log(1.4), np.log(9.0)))), ball_colour=BALL_COLOURS[ball],
        column_colours=cols, plate_colour=BRICK_COLOURS[int(rng.integers(len(BRICK_COLOURS)))],
        light=light, ambient=float(rng.uniform(0.15, 0.5)), distance_scale=float(rng.uniform(0.8, 1.25)),
        zoom=float(rng.uniform(0.8, 1.25)), yaw_deg=float(rng.uniform(-12, 12)),
        shift=(float(rng.uniform(-15, 15)), float(rng.uniform(-10, 10))), blur_px=float(rng.uniform(0.3, 1.3)),
        noise=float(rng.uniform(1.0, 4.0)), clutter=int(rng.integers(10, 80)), distortion=distortion, seed=seed)


def white_on_grey(seed: int = 0, ball_diameter: float = 1.8, distortion: bool = False) -> LegoScene:
    """The issue's hard case: small white balls on light-grey columns, light from one side."""
    return LegoScene(ball_diameter=ball_diameter, ball_colour=BALL_COLOURS["white"], column_colours=(LIGHT_GREY,),
                     plate_colour=(180, 180, 185), light=(-0.7, -0.2, 0.6), ambient=0.3, seed=seed,
                     distortion=distortion)
