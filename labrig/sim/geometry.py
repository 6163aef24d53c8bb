"""Pinhole cameras of the simulated rig, and the projective geometry the renderer needs.

Why this module exists: the simulated rig must have cameras whose projection
is known *exactly*, so that calibration and 3D tracking can be scored against
the truth. A :class:`Camera` holds K, R, t (world -> camera: x_c = R X + t),
its 3x4 matrix P = K [R | t] and the exact 11 DLT coefficients derived from P
(labrig's convention: 0-based pixels, upper-left origin, x right, y down).

It also holds the two pieces of projective maths the renderer and the ground
truth share, so that both agree pixel for pixel:

* :func:`ellipsoid_conics` - the image of an ellipsoid under a pinhole camera
  is exactly a conic (an ellipse when the ellipsoid lies in front of the
  camera); a pixel centre lies inside it iff its ray meets the ellipsoid.
* :func:`segment_distance` - distance of pixel centres to an image segment
  (limbs and the tail are drawn as capsules).

Optional mild radial lens distortion (``k1``) is modelled as the inverse map
``x_u = x_d (1 + k1 r_d^2)`` in normalised coordinates, so the image can be
warped with one precomputed remap; with distortion on, the DLT (a pinhole
model) is only approximate - that is the point of offering it.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.geometry.dlt import dlt_from_camera_matrix
from labrig.conventions import DEFAULT_CAMERA_NAMES, DEFAULT_CAMERA_SIDES


@dataclasses.dataclass(frozen=True)
class Camera:
    name: str
    side: str                 # "right" | "left": the side of the animal it films
    K: np.ndarray             # (3, 3) intrinsics, pixels
    R: np.ndarray             # (3, 3) world -> camera rotation
    t: np.ndarray             # (3,) world -> camera translation, mm
    width: int
    height: int
    k1: float = 0.0           # radial distortion (0 = ideal pinhole)

    @property
    def P(self) -> np.ndarray:
        return self.K @ np.hstack([self.R, self.t[:, None]])

    @property
    def dlt(self) -> np.ndarray:
        return dlt_from_camera_matrix(self.P)

    @property
    def centre(self) -> np.ndarray:
        """Camera centre in world mm."""
        return -self.R.T @ self.t

    def depth(self, xyz: np.ndarray) -> np.ndarray:
        """Distance along the optical axis (mm) of world points (..., 3)."""
        return np.asarray(xyz, float) @ self.R[2] + self.t[2]

    def project(self, xyz: np.ndarray, distort: bool = True) -> np.ndarray:
        """Pixel coordinates (..., 2) of world points (..., 3), with distortion if the camera has it."""
        xc = np.asarray(xyz, float) @ self.R.T + self.t
        z = xc[..., 2:3]
        n = xc[..., :2] / z
        if distort and self.k1:
            n = distort_normalised(n, self.k1)
        f = np.array([self.K[0, 0], self.K[1, 1]])
        c = np.array([self.K[0, 2], self.K[1, 2]])
        return n * f + c


def distort_normalised(n_u: np.ndarray, k1: float, iterations: int = 8) -> np.ndarray:
    """Invert x_u = x_d (1 + k1 r_d^2) by fixed-point iteration (mild k1 only)."""
    n_d = np.array(n_u, float)
    for _ in range(iterations):
        r2 = np.sum(n_d * n_d, axis=-1, keepdims=True)
        n_d = n_u / (1.0 + k1 * r2)
    return n_d


def undistort_maps(cam: Camera) -> tuple[np.ndarray, np.ndarray]:
    """cv2.remap maps: for each distorted output pixel, the ideal-pinhole pixel it shows."""
    fx, fy, cx, cy = cam.K[0, 0], cam.K[1, 1], cam.K[0, 2], cam.K[1, 2]
    u, v = np.meshgrid(np.arange(cam.width, dtype=np.float64), np.arange(cam.height, dtype=np.float64))
    xd, yd = (u - cx) / fx, (v - cy) / fy
    s = 1.0 + cam.k1 * (xd * xd + yd * yd)
    return (xd * s * fx + cx).astype(np.float32), (yd * s * fy + cy).astype(np.float32)


def look_at(centre, target, up=(0.0, 0.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """(R, t) of a camera at ``centre`` looking at ``target``, image y pointing down."""
    centre = np.asarray(centre, float)
    z = np.asarray(target, float) - centre
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, float))
    nx = np.linalg.norm(x)
    if nx < 1e-9:
        raise ValueError("camera looks straight along the up vector; choose another pose")
    x /= nx
    y = np.cross(z, x)
    R = np.stack([x, y, z])
    return R, -R @ centre


# (azimuth from the animal's side in degrees, positive = towards the front (+X),
#  elevation in degrees, distance in mm) per default camera. One camera of each
#  pair looks a little from above, the other nearly level with the animal, as in
#  the paper's Fig. 1 (two side cameras per side).
DEFAULT_POSES = ((14.0, 17.0, 430.0), (-16.0, 6.0, 410.0), (16.0, 6.0, 410.0), (-14.0, 17.0, 430.0))
TARGET = (0.0, 0.0, 18.0)
PIXELS_PER_MM = 5.5


def default_cameras(width: int = 2048, height: int = 700, distortion: bool = False) -> list[Camera]:
    """The four side cameras of the simulated rig (cam1, cam2 right side; cam3, cam4 left)."""
    if width < 64 or height < 64:
        raise ValueError(f"image size {width}x{height} is too small (min 64x64)")
    cams = []
    scale = width / 2048.0
    for i, ((az, el, dist), name, side) in enumerate(zip(DEFAULT_POSES, DEFAULT_CAMERA_NAMES, DEFAULT_CAMERA_SIDES)):
        sign = -1.0 if side == "right" else 1.0          # right side of the animal = negative Y
        a, e = np.radians(az), np.radians(el)
        centre = np.array(TARGET) + dist * np.array([np.sin(a) * np.cos(e), sign * np.cos(a) * np.cos(e), np.sin(e)])
        R, t = look_at(centre, TARGET)
        f = PIXELS_PER_MM * dist * scale
        K = np.array([[f, 0.0, width / 2.0 - 0.5 + 12.0 * (i - 1.5) * scale],
                      [0.0, f, height * 0.47],
                      [0.0, 0.0, 1.0]])
        k1 = (-0.04 if i % 2 == 0 else 0.03) if distortion else 0.0
        cams.append(Camera(name, side, K, R, t, width, height, k1))
    return cams


def jittered(cams: list[Camera], rng: np.random.Generator, deg: float, mm: float, k1: float) -> list[Camera]:
    """The cameras moved a little (each angle by up to ``deg``, the centre by up to ``mm`` per axis) and
    given a radial distortion of magnitude ``k1`` (random sign): how a real rig differs from its drawing."""
    out = []
    for cam in cams:
        a = np.radians(rng.uniform(-deg, deg, 3))
        rx = np.array([[1, 0, 0], [0, np.cos(a[0]), -np.sin(a[0])], [0, np.sin(a[0]), np.cos(a[0])]])
        ry = np.array([[np.cos(a[1]), 0, np.sin(a[1])], [0, 1, 0], [-np.sin(a[1]), 0, np.cos(a[1])]])
        rz = np.array([[np.cos(a[2]), -np.sin(a[2]), 0], [np.sin(a[2]), np.cos(a[2]), 0], [0, 0, 1]])
        R = rx @ ry @ rz @ cam.R
        centre = cam.centre + rng.uniform(-mm, mm, 3)
        sign = 1.0 if rng.uniform() < 0.5 else -1.0
        out.append(dataclasses.replace(cam, R=R, t=-R @ centre, k1=sign * float(k1)))
    return out


def ellipsoid_conics(P: np.ndarray, centre: np.ndarray, A: np.ndarray) -> np.ndarray:
    """Image conics (..., 3, 3) of ellipsoids {centre + A u : |u| <= 1}.

    P: (3, 4) camera matrix; centre (..., 3); A (..., 3, 3). The returned
    conic C is scaled so that a pixel h = (u, v, 1) lies inside the outline
    iff h^T C h <= 0, with h^T C h = -1 at the conic's centre.
    """
    centre = np.asarray(centre, float)
    A = np.asarray(A, float)
    lead = centre.shape[:-1]
    # Dual quadric of the ellipsoid: Q* = H diag(1,1,1,-1) H^T with H = [[A, c], [0, 1]].
    H = np.zeros(lead + (4, 4))
    H[..., :3, :3] = A
    H[..., :3, 3] = centre
    H[..., 3, 3] = 1.0
    D = np.diag([1.0, 1.0, 1.0, -1.0])
    Qs = H @ D @ np.swapaxes(H, -1, -2)
    Cs = P @ Qs @ P.T                                  # dual conic
    C = np.linalg.inv(Cs)
    # Normalise: value at the conic centre = -1 (inside negative).
    ctr = Cs[..., :2, 2] / Cs[..., 2:3, 2]             # centre of the conic = pole of the line at infinity
    h = np.concatenate([ctr, np.ones(lead + (1,))], axis=-1)
    val = np.einsum("...i,...ij,...j->...", h, C, h)
    return C / np.abs(val)[..., None, None] * np.where(val < 0, 1.0, -1.0)[..., None, None]


def conic_value(C: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """h^T C h for pixels uv (..., 2) against conics C (..., 3, 3) (broadcasting)."""
    h = np.concatenate([uv, np.ones(uv.shape[:-1] + (1,))], axis=-1)
    return np.einsum("...i,...ij,...j->...", h, C, h)


def conic_bbox(C: np.ndarray) -> tuple[float, float, float, float]:
    """(u0, u1, v0, v1) bounding box of one ellipse conic (3, 3)."""
    Cs = np.linalg.inv(C)                               # dual conic: tangent lines l^T Cs l = 0
    # Vertical tangents u = k: l = (1, 0, -k): Cs00 - 2k Cs02 + k^2 Cs22 = 0.
    def roots(a, b, c):
        disc = max(b * b - 4 * a * c, 0.0)
        r = np.sqrt(disc)
        return sorted(((-b - r) / (2 * a), (-b + r) / (2 * a)))
    u0, u1 = roots(Cs[2, 2], -2 * Cs[0, 2], Cs[0, 0])
    v0, v1 = roots(Cs[2, 2], -2 * Cs[1, 2], Cs[1, 1])
    return u0, u1, v0, v1


def segment_distance(uv: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points uv (..., 2) to the image segments a-b (..., 2) (broadcasting)."""
    ab = b - a
    L2 = np.maximum(np.sum(ab * ab, axis=-1), 1e-12)
    s = np.clip(np.sum((uv - a) * ab, axis=-1) / L2, 0.0, 1.0)
    p = a + s[..., None] * ab
    return np.linalg.norm(uv - p, axis=-1)
