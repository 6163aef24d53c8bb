"""Synthetic pinhole cameras and a stepped 25-marker object for the calibration tests.

Independent of labrig.sim on purpose: these tests check the maths against
cameras built directly from K, R, t.
"""
from __future__ import annotations

import numpy as np

W, H = 2048, 700


def look_at(center, target, up=(0.0, 0.0, 1.0)):
    """(R, t) of a camera at ``center`` looking at ``target`` (x right, y down in the image)."""
    center = np.asarray(center, float)
    z = np.asarray(target, float) - center
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ center


def camera_matrix(f=1800.0, center=(60.0, -450.0, 120.0), target=(60.0, 20.0, 20.0),
                  cx=W / 2, cy=H / 2, skew=0.0):
    K = np.array([[f, skew, cx], [0, f * 1.01, cy], [0, 0, 1.0]])
    R, t = look_at(center, target)
    return K @ np.c_[R, t], K, R, t


def rig_matrices():
    """Four cameras, two per side, like the treadmill rig."""
    specs = [((-80, -420, 110), (60, 20, 20)), ((220, -420, 110), (60, 20, 20)),
             ((-80, 460, 110), (60, 20, 20)), ((220, 460, 110), (60, 20, 20))]
    return [camera_matrix(center=c, target=t)[0] for c, t in specs]


def lego_object():
    """(25, 3) mm: markers on three stepped levels of a 128 x 48 mm structure."""
    i, j = np.divmod(np.arange(25), 5)
    return np.stack([32.0 * i, 12.0 * j, 9.6 * ((i + j) % 3) + 3.2], axis=1).astype(float)


def render_balls(uv, radius=5.0, size=(W, H), rng=None, noise=2.0):
    """(H, W, 3) u8 RGB: white anti-aliased balls at uv (NaN skipped) on a green belt
    with a few red bricks (bright in one channel only: must not be detected)."""
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    img = np.zeros((h, w, 3), np.float32)
    img[..., 1] = 120.0 + 20.0 * np.sin(xx / 90.0)
    img[..., 0] = 30.0
    img[..., 2] = 30.0
    img[200:260, 300:420, 0] = 230.0                  # a red brick
    pts = np.asarray(uv, float).reshape(-1, 2)
    radii = np.broadcast_to(np.asarray(radius, float), (len(pts),))
    for (x, y), radius in zip(pts, radii):
        if not np.isfinite(x):
            continue
        x0, x1 = int(max(0, x - 3 * radius)), int(min(w, x + 3 * radius + 1))
        y0, y1 = int(max(0, y - 3 * radius)), int(min(h, y + 3 * radius + 1))
        d = np.hypot(xx[y0:y1, x0:x1] - x, yy[y0:y1, x0:x1] - y)
        a = np.clip(radius + 0.5 - d, 0.0, 1.0)[..., None]
        img[y0:y1, x0:x1] = img[y0:y1, x0:x1] * (1 - a) + 240.0 * a
    if rng is not None:
        img += rng.normal(0.0, noise, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def ball_radii(L, xyz, radius=5.0):
    """(M,) px: balls of one size in mm look smaller further away (radius px at the mean depth)."""
    den = np.asarray(xyz, float) @ np.asarray(L, float)[8:11] + 1.0     # proportional to depth
    return radius * den.mean() / den


def mosaic_rggb(rgb):
    """(H, W) u8 RGGB Bayer mosaic of an RGB image (R at row 0, col 0)."""
    raw = np.empty(rgb.shape[:2], np.uint8)
    raw[0::2, 0::2] = rgb[0::2, 0::2, 0]
    raw[0::2, 1::2] = rgb[0::2, 1::2, 1]
    raw[1::2, 0::2] = rgb[1::2, 0::2, 1]
    raw[1::2, 1::2] = rgb[1::2, 1::2, 2]
    return raw

