"""SimRig: the simulated treadmill rig - cameras, scene, sensor, ground truth, calibration object.

Why this module exists: it is the one object the ``sim`` camera backend, the
calibration and tracking tests, the benchmarks and ``labrig sim`` use
(contract in docs/architecture.md, "Simulated rig").

Speed, by design (no pre-render-and-replay needed): everything static is
ray-cast once per camera (labrig.sim.treadmill); the mouse's poses and its
projections into every camera are computed once for the whole trial
(labrig.sim.scene); a frame is then a background copy, one remap of the belt
band, ~25 small rasterised primitives, a Bayer mosaic and two saturating
noise adds - about 8-15 ms for 2048x700 on one core (``benchmarks/bench_sim.py``).
Motion blur (the animal's box re-rendered at 3 instants and averaged) and
lens distortion (one remap) cost extra and are off by default.

Every image is deterministic in (seed, camera, frame): the scene comes from
the seed alone, and the per-frame sensor noise offset from (seed, camera, frame).

Scene families (labrig.sim.family): ``SimRig(seed, family="white-blue-trot")``
draws the fur, paws, belt, light, gain, noise, blur, camera pose changes, lens
distortion, speed and gait from the family's ranges, and the calibration is
then a simulated Lego calibration (the markers' projections with detection
noise, fitted by the DLT), not the exact camera matrices. Without a family the
scene is the legacy one (exact DLT), as before families existed.
"""
from __future__ import annotations

import functools

import cv2
import numpy as np

from labrig.bayer import debayer
from labrig.errors import ConfigError
from labrig.geometry.calibration import RigCalibration
from labrig.geometry.fit import fit_dlt
from labrig.sim import lego
from labrig.sim.family import Scene, draw_scene
from labrig.sim.gait import GaitConfig, simulate_motion
from labrig.sim.geometry import default_cameras, ellipsoid_conics, jittered, undistort_maps
from labrig.sim.mouse import Look, paw_tips, pose_mouse
from labrig.sim.scene import (darken_conic, draw_frame, paw_outline_tips, paw_visibility, project_scene, scene_bbox,
                              shifted)
from labrig.sim.sensor import NoiseBank, check_pattern, mosaic
from labrig.sim.treadmill import TreadmillView, belt_texture
from labrig.sim.truth import GroundTruth, find_events

SHADOW_AXES = (40.0, 15.0, 0.05)
BLUR_SPAN = 0.5            # motion blur: the exposure spans this share of the frame period, centred on the frame's instant
BLUR_INSTANTS = 3          # ... rendered at this many instants over it and averaged
SHARP_EXPOSURE_US = 100.0  # the exposure a sharp render records: an instant, as a short exposure is (0.1 ms smears a
#                            70 cm/s paw by < 0.3 px)
LEGO_CLICK_PX = 0.3        # simulated Lego calibration: marker detection noise (px, per axis)


class SimRig:
    """A simulated four-camera treadmill rig with a running mouse (see module docstring)."""

    def __init__(self, seed: int = 0, n_frames: int = 1000, rate_hz: float = 250.0, bayer: str = "RGGB",
                 width: int = 2048, height: int = 700, noise: float = 2.0, motion_blur: bool = False,
                 distortion: bool = False, gait: GaitConfig | None = None, family: str | None = None):
        try:
            check_pattern(bayer)
            if isinstance(seed, bool) or int(seed) != seed or seed < 0:
                raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
            if int(width) != width or int(height) != height or width < 2 or height < 2:
                raise ValueError(f"image size must be positive whole pixels, got {width}x{height}")
            if int(n_frames) != n_frames or n_frames < 1:
                raise ValueError(f"n_frames must be a positive integer, got {n_frames!r}")
            if not rate_hz > 0 or not np.isfinite(rate_hz):
                raise ValueError(f"rate_hz must be > 0, got {rate_hz!r}")
            if width % 2 or height % 2:
                raise ValueError(f"image size must be even for a Bayer mosaic, got {width}x{height}")
            if not noise >= 0 or not np.isfinite(noise):
                raise ValueError(f"noise must be a finite number >= 0, got {noise!r}")
            self.scene: Scene | None = draw_scene(family, int(seed)) if family is not None else None
            self.cameras = default_cameras(int(width), int(height), distortion)
            sc = self.scene
            if sc is not None:
                noise, motion_blur = sc.noise, sc.blur
                self.cameras = jittered(self.cameras, np.random.default_rng([int(seed), 23]), sc.pose_deg,
                                        sc.pose_mm, sc.distortion)
                distortion = any(c.k1 for c in self.cameras)
                self.look = Look(fur=sc.fur, leg=sc.leg, paw=sc.paw, body_scale=sc.body_scale,
                                 paw_scale=sc.paw_scale, paw_aspect=sc.paw_aspect)
                gait = gait or GaitConfig(speed_range=sc.speed_mm_s, gait=sc.gait, body_scale=sc.body_scale,
                                          paw_half_height=self.look.paw_half_height)
            else:
                self.look = Look()
        except (ValueError, TypeError) as exc:
            raise ConfigError(f"simulated rig: {exc}") from exc
        self.seed = int(seed)
        self.n_frames = int(n_frames)
        self.rate_hz = float(rate_hz)
        self.bayer = bayer
        self.width, self.height = int(width), int(height)
        self.noise = float(noise)
        self.motion_blur = bool(motion_blur)
        self.distortion = bool(distortion)
        streams = np.random.SeedSequence(self.seed).spawn(4)
        self._rng_motion, self._rng_texture, self._rng_bg, self._rng_noise = (np.random.default_rng(s) for s in streams)
        self.motion = simulate_motion(self._rng_motion, self.n_frames, self.rate_hz, gait)
        self.primitives = pose_mouse(self.motion, self.look)
        self._proj = [project_scene(cam, self.primitives) for cam in self.cameras]
        self._views: dict[int, TreadmillView] = {}
        self._maps: dict[int, tuple] = {}

    # ---- description -------------------------------------------------------------------------
    @property
    def camera_names(self) -> list[str]:
        return [c.name for c in self.cameras]

    @property
    def sides(self) -> list[str]:
        return [c.side for c in self.cameras]

    @property
    def exposure_us(self) -> float:
        """The exposure the simulated cameras record, matching the blur they render: BLUR_SPAN of the frame period
        with motion blur, else SHARP_EXPOSURE_US (written into an exported trial as a real rig records it)."""
        return BLUR_SPAN * 1e6 / self.rate_hz if self.motion_blur else SHARP_EXPOSURE_US

    @property
    def family(self) -> str:
        return self.scene.family if self.scene is not None else "legacy"

    @functools.cached_property
    def calibration(self) -> RigCalibration:
        """The DLT of every camera: exact (legacy scene), or a simulated Lego calibration (families)."""
        if self.scene is not None and self.scene.lego_calibration:
            rng = np.random.default_rng([self.seed, 29])
            pts = self.lego_points
            coefs = np.stack([fit_dlt(pts, cam.project(pts) + rng.normal(0.0, LEGO_CLICK_PX, (len(pts), 2)))
                              for cam in self.cameras])
            return RigCalibration(coefs=coefs, camera_names=self.camera_names, image_size=(self.width, self.height),
                                  object_points=self.lego_points,
                                  source=f"labrig.sim simulated Lego calibration (family {self.family}, "
                                         f"seed={self.seed}, markers +-{LEGO_CLICK_PX} px)")
        return RigCalibration(coefs=np.stack([c.dlt for c in self.cameras]), camera_names=self.camera_names,
                              image_size=(self.width, self.height), object_points=self.lego_points,
                              source=f"labrig.sim exact camera matrices (seed={self.seed}"
                                     f"{', lens distortion: DLT approximate' if self.distortion else ''})")

    # ---- ground truth ------------------------------------------------------------------------
    @functools.cached_property
    def truth(self) -> GroundTruth:
        """Paw tips (labrig/track/README.md) in 3D and in every camera: in 3D the lowest point of each paw
        (its sole), in a camera the bottom of the paw's outline below the outline's centre, as that camera
        sees it (:func:`labrig.sim.scene.paw_outline_tips`; the sole's projection is ``sole_uv``).

        A paw is visible in a camera when its centre pixel is painted by the paw itself.
        """
        centre = self.motion.paws
        tip = paw_tips(self.primitives)
        uv = np.stack([paw_outline_tips(cam, self.primitives) for cam in self.cameras], axis=1)   # (F, C, 4, 2)
        sole_uv = np.stack([cam.project(tip) for cam in self.cameras], axis=1)
        centre_uv = np.stack([cam.project(centre) for cam in self.cameras], axis=1)
        uv_pin = np.stack([cam.project(centre, distort=False) for cam in self.cameras], axis=1)
        vis = np.stack([paw_visibility(cam, pr, self.primitives, uv_pin[:, c])
                        for c, (cam, pr) in enumerate(zip(self.cameras, self._proj))], axis=1)
        events = find_events(uv, vis, self.sides, self.camera_names, self.width, self.height)
        return GroundTruth(xyz=tip, uv=uv, visible=vis, events=events, camera_names=self.camera_names,
                           stance=self.motion.stance.copy(), belt_speed=self.motion.belt_speed.copy(),
                           centre_uv=centre_uv, sole_uv=sole_uv)

    # ---- rendering ---------------------------------------------------------------------------
    def _cam(self, c) -> int:
        if isinstance(c, str) and c in self.camera_names:
            return self.camera_names.index(c)
        if isinstance(c, (int, np.integer)) and 0 <= c < len(self.cameras):
            return int(c)
        raise ConfigError(f"simulated rig has no camera {c!r} (0..{len(self.cameras) - 1} or {self.camera_names})")

    def _frame(self, f) -> int:
        if not isinstance(f, (int, np.integer)) or not 0 <= f < self.n_frames:
            raise ConfigError(f"frame {f!r} is outside the simulated trial (0..{self.n_frames - 1})")
        return int(f)

    def view(self, c) -> TreadmillView:
        c = self._cam(c)
        if c not in self._views:
            tex = self._texture
            bg_rng = np.random.default_rng([self.seed, 17, c])
            self._views[c] = TreadmillView(self.cameras[c], tex, bg_rng)
        return self._views[c]

    @functools.cached_property
    def _texture(self) -> np.ndarray:
        if self.scene is None:
            return belt_texture(self._rng_texture)
        return belt_texture(self._rng_texture, self.scene.belt_rgb, self.scene.belt_contrast)

    @functools.cached_property
    def _noise(self) -> NoiseBank:
        return NoiseBank(self._rng_noise, self.width * self.height, self.noise)

    def _distort(self, c: int, img: np.ndarray, nearest: bool = False) -> np.ndarray:
        if not self.distortion:
            return img
        if c not in self._maps:
            self._maps[c] = undistort_maps(self.cameras[c])
        mx, my = self._maps[c]
        return cv2.remap(img, mx, my, cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)

    def _ground(self, c: int, f: int) -> np.ndarray:
        """Treadmill with the moving belt and the animal's soft shadow, no animal."""
        cam, m = self.cameras[c], self.motion
        img = self.view(c).render(m.belt_offset[f])
        yaw = m.yaw[f]
        R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
        centre = np.array([m.body_xy[f, 0], m.body_xy[f, 1], 0.05])
        sc = self.scene
        axes = SHADOW_AXES if sc is None else tuple(np.multiply(SHADOW_AXES, [sc.body_scale, sc.body_scale, 1.0]))
        darken_conic(img, ellipsoid_conics(cam.P, centre, R @ np.diag(axes)), 0.35 if sc is None else sc.shadow)
        return img

    @property
    def _light(self) -> tuple[float, float, float] | None:
        sc = self.scene
        return None if sc is None else (sc.light_dir[0], sc.light_dir[1], sc.light_strength)

    def _exposed(self, img: np.ndarray) -> np.ndarray:
        """The family's exposure / gain on the whole image (saturating)."""
        if self.scene is not None and self.scene.gain != 1.0:
            cv2.convertScaleAbs(img, dst=img, alpha=self.scene.gain)
        return img

    def _render_at(self, c: int, f: int, labels=None) -> np.ndarray:
        img = self._ground(c, f)
        draw_frame(img, self._proj[c], self.primitives, f, labels=labels, light=self._light)
        return self._exposed(img) if labels is None else img

    def _render_blurred(self, c: int, f: int) -> np.ndarray:
        """Motion blur: the animal rendered at BLUR_INSTANTS instants over BLUR_SPAN of the frame period (centred on
        the frame's instant), averaged: what an exposure of ``exposure_us`` records.

        Only the animal's box is re-rendered (the belt moves < 1.5 px in that time).
        """
        cam = self.cameras[c]
        base = self._ground(c, f)
        subs = []
        for d in np.linspace(-BLUR_SPAN / 2, BLUR_SPAN / 2, BLUR_INSTANTS):
            prims = pose_mouse(self.motion.at(f + d), self.look)
            subs.append((prims, project_scene(cam, prims)))
        boxes = [scene_bbox(pr, 0, self.width, self.height) for _, pr in subs]
        boxes = [b for b in boxes if b is not None]
        if not boxes:
            draw_frame(base, self._proj[c], self.primitives, f, light=self._light)
            return self._exposed(base)
        x0, x1 = min(b[0] for b in boxes), max(b[1] for b in boxes)
        y0, y1 = min(b[2] for b in boxes), max(b[3] for b in boxes)
        acc = np.zeros((y1 - y0, x1 - x0, 3), np.float32)
        for prims, pr in subs:
            crop = base[y0:y1, x0:x1].copy()
            draw_frame(crop, shifted(pr, 0, x0, y0), prims, 0, light=self._light)
            acc += crop
        base[y0:y1, x0:x1] = (acc / len(subs) + 0.5).astype(np.uint8)
        return self._exposed(base)

    def render_rgb(self, c, f) -> np.ndarray:
        """(H, W, 3) u8: camera c's frame f before the colour filter (no sensor noise)."""
        c, f = self._cam(c), self._frame(f)
        img = self._render_blurred(c, f) if self.motion_blur else self._render_at(c, f)
        return self._distort(c, img)

    def render_labels(self, c, f) -> np.ndarray:
        """(H, W) u8: 0 for the treadmill, else 1 + index into ``primitives.names`` of what is seen."""
        c, f = self._cam(c), self._frame(f)
        labels = np.zeros((self.height, self.width), np.uint8)
        self._render_at(c, f, labels=labels)
        return self._distort(c, labels, nearest=True)

    def noise_offset(self, c: int, f: int) -> int:
        return int(np.random.default_rng([self.seed, 101 + c, f + 1]).integers(NoiseBank.PAD))

    def render_bayer(self, c, f) -> np.ndarray:
        """(H, W) u8 Bayer mosaic (pattern ``self.bayer``) with sensor noise; deterministic in (seed, c, f)."""
        c, f = self._cam(c), self._frame(f)
        raw = mosaic(self.render_rgb(c, f), self.bayer)
        return self._noise.apply(raw, self.noise_offset(c, f))

    def render_recorded(self, c, f) -> np.ndarray:
        """(H, W, 3) u8: camera c's frame f as the recorder stores it - the noisy Bayer mosaic,
        debayered by labrig.bayer (what tracking sees on a real rig)."""
        return debayer(self.render_bayer(c, f), self.bayer)

    # ---- calibration object ------------------------------------------------------------------
    @property
    def lego_points(self) -> np.ndarray:
        return lego.marker_points()

    @functools.cached_property
    def _lego(self) -> lego.LegoObject:
        return lego.LegoObject()

    def render_calibration_rgb(self, c) -> np.ndarray:
        c = self._cam(c)
        img = self.view(c).render(0.0)
        self._lego.draw(img, self.cameras[c])
        return self._distort(c, img)

    def render_calibration(self, c) -> np.ndarray:
        """(H, W) u8 Bayer calibration image of camera c: the Lego object on the belt, no mouse."""
        c = self._cam(c)
        raw = mosaic(self.render_calibration_rgb(c), self.bayer)
        return self._noise.apply(raw, self.noise_offset(c, -1))

    @functools.cached_property
    def marker_uv(self) -> np.ndarray:
        """(C, 25, 2) true pixel centres of the markers (with lens distortion if on)."""
        return np.stack([cam.project(self.lego_points) for cam in self.cameras])

    @functools.cached_property
    def marker_visible(self) -> np.ndarray:
        """(C, 25) bool: the marker's centre ray reaches the camera unobstructed and lies in the image."""
        return np.stack([self._lego.visible(cam) for cam in self.cameras])
