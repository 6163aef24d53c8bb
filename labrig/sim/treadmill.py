"""The treadmill as each camera sees it: a static background plus a moving belt texture.

Why this module exists: rendering must reach >= 50 full 2048x700 frames per
second per core, so everything that does not move is ray-cast once per camera
(:class:`TreadmillView`): the far backdrop, the side frames of the treadmill,
the floor, and for every belt pixel the belt-surface coordinates (X, Y) its
ray hits. Per frame the belt is then one ``cv2.remap`` of a periodic
chroma-key-green texture shifted by the belt's travel (pixels exactly follow
the 3D belt surface, whatever the camera pose), copied onto the background.

World mm: belt top is the plane Z = 0, |Y| <= BELT_HALF_WIDTH; the belt moves
in -X (the animal runs towards +X). Lighting is constant (LED panels).
"""
from __future__ import annotations

import cv2
import numpy as np

from labrig.sim.geometry import Camera

BELT_HALF_WIDTH = 46.0
BELT_HALF_LENGTH = 320.0
FRAME_Y = 50.0          # the treadmill's side frames stand at |Y| = FRAME_Y
FRAME_DEPTH = 42.0      # frame height below the belt surface
FAR_RAIL_TOP = 7.0      # the far frame rises this much above the belt
BACKDROP_Y = 420.0
TEX_PX_PER_MM = 4.0
TEX_PERIOD_MM = 512.0
BELT_GREEN = (104, 206, 64)
SUBSTEPS = 4            # sub-texel belt positions (1/16 mm at 4 texels per mm)


def _blur_periodic(img: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur that wraps around in x (the belt is a loop) and reflects in y."""
    pad = int(3 * sigma) + 1
    wide = np.concatenate([img[:, -pad:], img, img[:, :pad]], axis=1)
    return cv2.GaussianBlur(wide, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)[:, pad:-pad]


def belt_texture(rng: np.random.Generator, colour: tuple[int, int, int] = BELT_GREEN,
                 contrast: float = 1.0) -> np.ndarray:
    """Periodic (in X) RGB belt texture, (2 W px, period px, 3) u8: by default fluorescent green paint."""
    h = int(2 * BELT_HALF_WIDTH * TEX_PX_PER_MM) + 8
    w = int(TEX_PERIOD_MM * TEX_PX_PER_MM)
    base = np.array(colour, np.float32)
    coarse = _blur_periodic(rng.standard_normal((h, w)).astype(np.float32), 18)
    coarse /= coarse.std() + 1e-9
    mid = _blur_periodic(rng.standard_normal((h, w)).astype(np.float32), 3)
    mid /= mid.std() + 1e-9
    fine = rng.standard_normal((h, w)).astype(np.float32)
    light = 1.0 + (0.07 * contrast) * coarse + (0.035 * contrast) * mid + (0.02 * contrast) * fine
    # A few scuffs and a seam across the belt so its motion is visible.
    for _ in range(40):
        cx, cy = rng.uniform(0, w), rng.uniform(0, h)
        ax, ay = rng.uniform(4, 18), rng.uniform(1.5, 5)
        cv2.ellipse(light, (int(cx), int(cy)), (int(ax), int(ay)), float(rng.uniform(0, 180)), 0, 360,
                    float(rng.uniform(0.84, 0.93)), -1)
    light[:, int(0.37 * w):int(0.37 * w) + 6] *= 0.78
    tex = np.clip(base[None, None] * light[..., None], 0, 255).astype(np.uint8)
    return _blur_periodic(tex, 0.8)


class TreadmillView:
    """The static background and the belt pixel map of one camera."""

    def __init__(self, cam: Camera, texture: np.ndarray, rng: np.random.Generator):
        self.cam = cam
        self.texture = texture
        H, W = cam.height, cam.width
        M = cam.R.T @ np.linalg.inv(cam.K)            # pixel (u, v, 1) -> world ray direction
        u = np.arange(W, dtype=np.float64)
        v = np.arange(H, dtype=np.float64)
        d = [np.add.outer(M[k, 1] * v + M[k, 2], M[k, 0] * u) for k in range(3)]   # (H, W) each
        C = cam.centre
        side = -1.0 if cam.side == "right" else 1.0
        best = np.full((H, W), np.inf)
        what = np.zeros((H, W), np.uint8)             # 0 floor, 1 belt, 2 near frame, 3 far frame, 4 backdrop

        def plane(axis, value):
            """Ray parameter and the hit point's coordinates for the plane X[axis] = value."""
            lam = (value - C[axis]) / d[axis]
            return lam, [C[k] + lam * d[k] if k != axis else None for k in range(3)]

        def consider(code, lam, ok):
            better = ok & (lam > 0) & (lam < best)
            best[better] = lam[better]
            what[better] = code

        with np.errstate(divide="ignore", invalid="ignore"):
            lam, (bx, by, _) = plane(2, 0.0)
            consider(1, lam, (np.abs(by) <= BELT_HALF_WIDTH) & (np.abs(bx) <= BELT_HALF_LENGTH))
            for code, y, ztop in ((2, side * FRAME_Y, 0.0), (3, -side * FRAME_Y, FAR_RAIL_TOP)):
                lam, (px, _, pz) = plane(1, y)
                consider(code, lam, (pz <= ztop) & (pz >= -FRAME_DEPTH) & (np.abs(px) <= BELT_HALF_LENGTH + 40))
                if code == 2:
                    near_z = pz
            lam, (_, _, back_z) = plane(1, -side * BACKDROP_Y)
            consider(4, lam, np.ones((H, W), bool))
        belt_xy = np.stack([bx, by], -1)
        bg = np.empty((H, W, 3), np.float32)
        floor = np.array([34, 34, 38], np.float32)
        bg[:] = floor
        # Backdrop: a matte grey-blue wall, lighter towards the top.
        zb = np.clip((back_z + 60.0) / 260.0, 0.0, 1.0)
        wall = np.array([96, 104, 116], np.float32)[None, None] * (0.7 + 0.45 * zb[..., None])
        m = what == 4
        bg[m] = wall[m]
        # Far frame: dark anodised rail; near frame: lighter aluminium profile with grooves.
        bg[what == 3] = (52, 54, 58)
        grooves = 1.0 - 0.25 * (np.abs(np.mod(near_z, 14.0) - 7.0) < 1.0)
        nm = what == 2
        bg[nm] = np.array([128, 130, 134], np.float32) * grooves[nm][:, None]
        bg += 1.5 * rng.standard_normal(bg.shape, dtype=np.float32)
        self.background = np.clip(bg, 0, 255).astype(np.uint8)
        # Belt region: rows holding belt pixels, its mask and texture coordinates.
        belt = what == 1
        rows = np.flatnonzero(belt.any(axis=1))
        if rows.size == 0:
            raise ValueError(f"{cam.name} does not see the belt; check its pose")
        self.r0, self.r1 = int(rows[0]), int(rows[-1]) + 1
        self.belt_mask = belt[self.r0:self.r1]
        xy = belt_xy[self.r0:self.r1]
        xy = np.where(self.belt_mask[..., None], xy, 0.0)
        period = texture.shape[1]
        map_x = np.mod(xy[..., 0] * TEX_PX_PER_MM, period)
        map_y = (xy[..., 1] + BELT_HALF_WIDTH) * TEX_PX_PER_MM
        off = ~self.belt_mask
        map_x[off], map_y[off] = 0.0, -100.0          # outside the source (in y): remap leaves them alone
        # Fixed-point maps (fast remap); the belt's travel is applied as an integer texel shift of
        # the int16 map plus one of SUBSTEPS pre-shifted copies of a double-width texture.
        self._map_i, self._map_f = cv2.convertMaps(map_x.astype(np.float32), map_y.astype(np.float32),
                                                   cv2.CV_16SC2)
        self._period = period
        wide = np.concatenate([texture, texture, texture[:, :2]], axis=1)
        xs = np.arange(wide.shape[1] - 1, dtype=np.float32)
        self._tex = []
        for j in range(SUBSTEPS):
            mx = np.broadcast_to(xs[None, :-1] + j / SUBSTEPS, (wide.shape[0], xs.size - 1))
            my = np.broadcast_to(np.arange(wide.shape[0], dtype=np.float32)[:, None], mx.shape)
            self._tex.append(cv2.remap(wide, np.ascontiguousarray(mx), np.ascontiguousarray(my), cv2.INTER_LINEAR,
                                       borderMode=cv2.BORDER_REPLICATE))
        if not self._map_i.flags.c_contiguous or not np.little_endian:
            raise RuntimeError("belt map must be a contiguous little-endian int16 array")
        self._shifted = np.empty_like(self._map_i)
        # Paint a static belt into the background too.
        self._belt_into(self.background, 0.0)

    def _belt_into(self, img: np.ndarray, offset_mm: float) -> None:
        texels = np.mod(offset_mm * TEX_PX_PER_MM, self._period)
        whole = int(np.floor(texels))
        sub = int(np.rint((texels - whole) * SUBSTEPS))
        if sub == SUBSTEPS:
            whole, sub = (whole + 1) % self._period, 0
        # Add `whole` to the x half of every (x, y) int16 pair at once: as uint32 words (little-endian)
        # the x half is the low one, and x + whole never overflows it (x >= 0, x + whole < 2^15).
        np.add(self._map_i.view(np.uint32), np.uint32(whole), out=self._shifted.view(np.uint32))
        cv2.remap(self._tex[sub], self._shifted, self._map_f, cv2.INTER_LINEAR, dst=img[self.r0:self.r1],
                  borderMode=cv2.BORDER_TRANSPARENT)

    def render(self, offset_mm: float, out: np.ndarray | None = None) -> np.ndarray:
        """(H, W, 3) u8: background with the belt moved by ``offset_mm`` (belt travel, -X)."""
        if out is None:
            img = self.background.copy()
        else:
            img = out
            np.copyto(img, self.background)
        self._belt_into(img, offset_mm)
        return img
