"""The simulated mouse as 3D primitives (ellipsoids and capsules), frame by frame.

Why this module exists: the renderer and the ground truth must agree on what
covers what, so the mouse is described once, as a fixed list of primitives
whose poses follow the gait model. Ellipsoids (body, haunch, head, ears, nose,
paws) project exactly to image ellipses; capsules (legs, tail segments) to
thick image segments. Everything is vectorised over frames; no drawing here.

Colours are RGB uint8: by default a dark (C57BL/6-like) body, pink paws - the
tracked objects - and pink distractors (tail, ears, nose) as in the paper's
Sec. 2.1.2. A :class:`Look` (from a scene family, labrig.sim.family) changes
the fur, leg and paw colours, the body size and the paw size and shape.
The paw tip of the 3D ground truth is the lowest point of the paw ellipsoid (its
sole; :func:`paw_tips`); in each camera the 2D truth is the tip as that camera sees
it, the bottom of the paw's outline below its centre (labrig.sim.scene.paw_outline_tips),
the point the tracker reports (labrig/track/README.md).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.conventions import PAWS
from labrig.sim.gait import GIRDLE_X, PAW_HALF_HEIGHT, Motion

BODY = (46, 40, 40)
LEG = (58, 50, 50)
PINK_PAW = (236, 148, 170)
PINK_TAIL = (206, 146, 150)
PINK_EAR = (214, 140, 156)
PINK_NOSE = (240, 150, 176)
EYE = (12, 10, 10)

# name, body-frame centre (x, y, z) mm, semi-axes (a, b, c) mm, pitch deg, colour
ELLIPSOIDS = (
    ("haunch", (-16.0, 0.0, 17.5), (22.0, 14.5, 11.5), 0.0, BODY),
    ("body", (4.0, 0.0, 17.0), (34.0, 13.0, 11.0), -4.0, BODY),
    ("head", (40.0, 0.0, 19.0), (15.5, 9.5, 9.0), -14.0, BODY),
    ("ear_right", (33.0, -7.0, 28.0), (3.2, 1.2, 4.8), 10.0, PINK_EAR),
    ("ear_left", (33.0, 7.0, 28.0), (3.2, 1.2, 4.8), 10.0, PINK_EAR),
    ("eye_right", (46.0, -6.8, 22.0), (1.6, 1.0, 1.4), 0.0, EYE),
    ("eye_left", (46.0, 6.8, 22.0), (1.6, 1.0, 1.4), 0.0, EYE),
    ("nose", (55.0, 0.0, 15.5), (2.4, 2.2, 2.0), 0.0, PINK_NOSE),
)
# Paw semi-axes (length, width, height); the height is the gait's resting paw-centre height.
PAW_AXES = np.column_stack([[2.6, 4.6, 2.6, 4.6], [1.8, 2.1, 1.8, 2.1], PAW_HALF_HEIGHT])
LEG_RADIUS = np.array([1.7, 2.1, 1.7, 2.1])
HIP_Y = np.array([-6.5, -7.5, 6.5, 7.5])
HIP_Z = np.array([11.0, 11.5, 11.0, 11.5])
TAIL_SEGMENTS = 9
TAIL_LENGTH = 85.0


@dataclasses.dataclass(frozen=True)
class Look:
    """The animal's colours and proportions (the default is the legacy C57BL/6-like mouse)."""
    fur: tuple[int, int, int] = BODY
    leg: tuple[int, int, int] = LEG
    paw: tuple[int, int, int] = PINK_PAW
    body_scale: float = 1.0
    paw_scale: float = 1.0
    paw_aspect: float = 1.0              # paw length / width, relative to the default shape

    @property
    def paw_axes(self) -> np.ndarray:
        """(4, 3) paw semi-axes (length, width, height), mm."""
        a = np.sqrt(self.paw_aspect)
        return PAW_AXES * np.array([self.paw_scale * a, self.paw_scale / a, self.paw_scale])

    @property
    def paw_half_height(self) -> tuple[float, ...]:
        return tuple(float(x) for x in self.paw_axes[:, 2])


def paw_tips(prims: "Primitives") -> np.ndarray:
    """(F, 4, 3) lowest point of each paw ellipsoid (centre + A u with u minimising z on the sphere)."""
    A = prims.e_axes[:, prims.paw_index]                     # (F, 4, 3, 3)
    row = A[..., 2, :]                                       # z = c_z + row . u
    u = -row / np.linalg.norm(row, axis=-1, keepdims=True)
    return prims.e_centre[:, prims.paw_index] + np.einsum("fpij,fpj->fpi", A, u)


@dataclasses.dataclass
class Primitives:
    """Fixed list of primitives, posed in every frame (F frames)."""
    names: list[str]          # ellipsoid names then capsule names
    e_centre: np.ndarray      # (F, E, 3)
    e_axes: np.ndarray        # (F, E, 3, 3): point = centre + A @ u, |u| <= 1
    e_colour: np.ndarray      # (E, 3) u8
    c_a: np.ndarray           # (F, S, 3) capsule end points
    c_b: np.ndarray           # (F, S, 3)
    c_radius: np.ndarray      # (S,) mm
    c_colour: np.ndarray      # (S, 3) u8
    paw_index: np.ndarray     # (4,) index of each paw among the ellipsoids
    leg_of: np.ndarray        # (S,) paw whose leg this capsule is, -1 for others

    @property
    def n_ellipsoids(self) -> int:
        return self.e_centre.shape[1]

    @property
    def n_capsules(self) -> int:
        return self.c_a.shape[1]


def _rz(yaw):
    c, s = np.cos(yaw), np.sin(yaw)
    z, o = np.zeros_like(yaw), np.ones_like(yaw)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _ry(pitch_deg):
    p = np.radians(pitch_deg)
    c, s = np.cos(p), np.sin(p)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def pose_mouse(motion: Motion, look: Look | None = None) -> Primitives:
    """Primitives of the mouse in every frame of ``motion`` (``look``: colours and proportions)."""
    look = look or Look()
    k = look.body_scale
    recolour = {BODY: look.fur}
    F = motion.n_frames
    Rz = _rz(motion.yaw)                                             # (F, 3, 3)
    origin = np.concatenate([motion.body_xy, np.zeros((F, 1))], -1)  # (F, 3)

    def to_world(local):                                             # local (..., 3) body frame
        return origin[:, None] + np.einsum("fij,...j->f...i", Rz, np.asarray(local, float))

    names, centres, axes, colours = [], [], [], []
    for name, c, ax, pitch, col in ELLIPSOIDS:
        names.append(name)
        centres.append(to_world(k * np.array(c)[None])[:, 0])
        axes.append(Rz @ (_ry(pitch) @ np.diag(k * np.array(ax))))
        colours.append(recolour.get(col, col))
    paw_axes = look.paw_axes
    paw_index = np.arange(len(names), len(names) + 4)
    for p in range(4):
        names.append(PAWS[p])
        centres.append(motion.paws[:, p])
        axes.append(Rz @ np.diag(paw_axes[p]))
        colours.append(look.paw)

    # Legs: hip/shoulder joint to the back end of the paw.
    heading = Rz[:, :, 0]                                            # (F, 3)
    c_a, c_b, rad, ccol, leg_of, cnames = [], [], [], [], [], []
    for p in range(4):
        joint = to_world(k * np.array([[GIRDLE_X[p] - 2.0, HIP_Y[p], HIP_Z[p]]]))[:, 0]
        paw_back = motion.paws[:, p] - 0.55 * paw_axes[p, 0] * heading + [0.0, 0.0, 0.6 * look.paw_scale]
        c_a.append(joint); c_b.append(paw_back); rad.append(k * LEG_RADIUS[p]); ccol.append(look.leg)
        leg_of.append(p); cnames.append(f"leg_{p}")
    # Tail: from the base down to the belt, waving sideways with the stride.
    s = np.linspace(0.0, 1.0, TAIL_SEGMENTS + 1)
    phase = 2 * np.pi * motion.phase
    for seg in range(TAIL_SEGMENTS):
        pts = []
        for sk in (s[seg], s[seg + 1]):
            wave = 7.0 * sk ** 1.3 * np.sin(phase - 3.0 * sk)
            loc = k * np.stack([np.full(F, -36.0 - TAIL_LENGTH * sk), wave,
                                np.full(F, 13.0 * (1 - sk) ** 1.6 + 1.2 * sk)], -1)
            pts.append(origin + np.einsum("fij,fj->fi", Rz, loc))
        c_a.append(pts[0]); c_b.append(pts[1])
        rad.append(k * (1.7 - 0.9 * (seg + 0.5) / TAIL_SEGMENTS)); ccol.append(PINK_TAIL)
        leg_of.append(-1); cnames.append(f"tail_{k}")
    return Primitives(names=names + cnames,
                      e_centre=np.stack(centres, 1), e_axes=np.stack(axes, 1),
                      e_colour=np.array(colours, np.uint8),
                      c_a=np.stack(c_a, 1), c_b=np.stack(c_b, 1), c_radius=np.array(rad),
                      c_colour=np.array(ccol, np.uint8), paw_index=paw_index,
                      leg_of=np.array(leg_of))
