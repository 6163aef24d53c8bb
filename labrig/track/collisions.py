"""Collision logic: type II detection, type III resolution, hidden-paw remapping, swaps.

Pure functions and small state objects; the pipeline calls them per frame.

* Type II (front and hind paw of one side close in one camera): detected on
  the 2D distance of the two paws' predicted positions in that camera, with
  hysteresis (enter below ``threshold``, leave above ``threshold + hysteresis``)
  and only from ``start_frame`` on (the spline fit needs a history). The
  original used horizontal distance only and no hysteresis on leaving.
* Type III (a paw's detection jumped to the other side's paw): a candidate
  pair whose 3D point is close to the other side's paw, or that moves against
  the paw's expected direction, is penalised; the pair with the smallest
  combined fusion score + reconstruction error wins (``choose_pair``).
* Hidden paw: when only one camera of a pair has a credible detection, the 3D
  point is the point on that camera's ray nearest the Kalman prediction and is
  projected back into the other camera (``ray_point``): status remapped.
* Swap: front paw behind the hind paw along the running direction (world X)
  by more than ``margin`` mm.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from labrig.geometry.dlt import reconstruct
from labrig.geometry.lens import undistort_cameras


@dataclasses.dataclass
class TypeIIDetector:
    threshold: float = 60.0
    hysteresis: float = 50.0
    start_frame: int = 20
    active: bool = False

    def update(self, frame: int, front_uv: ArrayLike, hind_uv: ArrayLike) -> bool:
        d = float(np.hypot(front_uv[0] - hind_uv[0], front_uv[1] - hind_uv[1]))
        if not np.isfinite(d) or frame < self.start_frame:
            self.active = False
        elif self.active:
            self.active = d < self.threshold + self.hysteresis
        else:
            self.active = d < self.threshold
        return self.active


@dataclasses.dataclass
class PairChoice:
    i: int | None           # candidate index in camera a (None = not seen)
    j: int | None
    xyz: np.ndarray
    residual: float
    cost: float
    type3: bool = False


def choose_pair(L2: np.ndarray, cand_a: ArrayLike, cand_b: ArrayLike, score_a: ArrayLike, score_b: ArrayLike, *,
                pred_xyz: np.ndarray | None, other_xyz: np.ndarray | None = None, rivals: Sequence = (),
                gate_mm: float = np.inf,
                expected_dir: float | None = None, res_tol: float = 3.0, res_max: float = 8.0,
                other_min_mm: float = 8.0, w_res: float = 1.0, w_dir: float = 0.5,
                pred_tol_mm: float = 10.0, w_pred: float = 1.0, exclude: Sequence = (),
                exclude_mm: float = 0.0, z_range: tuple[float, float] = (-np.inf, np.inf),
                lateral: tuple[float, float] | None = None,
                lateral_other: float | None = None) -> PairChoice | None:
    """Best (i, j) among the top candidates of the two cameras of one side.

    L2: (2, 11) DLT of the pair; cand_a/b: (n, 2) candidate points; score_a/b:
    (n,) fusion scores (lower better). The cost adds the DLT residual, the 3D
    distance to the Kalman prediction, and type III / direction penalties. Returns None when no pair reconstructs
    with a residual below ``res_max`` px (one camera does not see the paw).
    ``exclude``: 3D points already taken by other paws this frame; a pair within
    ``exclude_mm`` of one is not taken (two paws are never in one place).
    ``z_range``: (low, high) world Z (mm, up from the belt) a paw can be at; a pair
    above it is the nose, an ear or the body seen at the wrong depth, below it a ghost.
    ``lateral``: (y_ref, tol) mm; a pair whose world Y is farther than tol from y_ref is
    not this paw (a wrong match at the wrong depth, or the other side's paw).
    ``lateral_other``: the world Y reference (mm) of the other side's paw of the same girdle; a pair
    nearer it than ``lateral``'s reference is that paw's, not this one's (see :func:`nearer_other_side`).
    """
    na, nb = len(cand_a), len(cand_b)
    if na == 0 or nb == 0:
        return None
    uv = np.empty((na, nb, 2, 2))
    uv[:, :, 0] = np.asarray(cand_a)[:, None]
    uv[:, :, 1] = np.asarray(cand_b)[None, :]
    xyz, res, _ = reconstruct(L2, uv)
    cost = np.asarray(score_a)[:, None] + np.asarray(score_b)[None, :] \
        + w_res * np.minimum(res / res_tol, 4.0)
    if pred_xyz is not None and np.all(np.isfinite(pred_xyz)):
        # Two cameras with a short baseline accept a wrong match along the epipolar
        # line (a ghost at the wrong depth): keep the 3D point near the prediction.
        cost = cost + w_pred * np.minimum(np.linalg.norm(xyz - pred_xyz, axis=-1) / pred_tol_mm, 4.0)
    # A pair nearer another paw's prediction than this paw's is that other paw
    # (type II: the same-side paw; type III: the other side's): never take it.
    own_d = np.linalg.norm(xyz - pred_xyz, axis=-1) if pred_xyz is not None else np.zeros((na, nb))
    taken = np.zeros((na, nb), bool)
    for r in rivals:
        if r is not None and np.all(np.isfinite(r)):
            taken |= np.linalg.norm(xyz - r, axis=-1) < own_d
    taken |= own_d > gate_mm
    taken |= (xyz[..., 2] < z_range[0]) | (xyz[..., 2] > z_range[1])
    if lateral is not None:
        taken |= ~(np.abs(xyz[..., 1] - lateral[0]) <= lateral[1])
        if lateral_other is not None:
            taken |= nearer_other_side(xyz[..., 1], lateral[0], lateral_other)
    for x in exclude:
        if x is not None and np.all(np.isfinite(x)):
            taken |= np.linalg.norm(xyz - x, axis=-1) < exclude_mm
    type3 = np.zeros((na, nb), bool)
    if other_xyz is not None and np.all(np.isfinite(other_xyz)):
        near = np.linalg.norm(xyz - other_xyz, axis=-1) < other_min_mm
        type3 |= near
        cost = cost + 2.0 * near
    if expected_dir is not None and pred_xyz is not None and np.all(np.isfinite(pred_xyz)):
        step = xyz[..., 0] - pred_xyz[0]
        against = np.sign(step) == -np.sign(expected_dir)
        cost = cost + w_dir * (against & (np.abs(step) > 5.0))
    cost = np.where(np.isfinite(res) & ~taken, cost, np.inf)
    k = int(np.argmin(cost))
    i, j = divmod(k, nb)
    if not np.isfinite(cost[i, j]) or res[i, j] > res_max:
        return None
    return PairChoice(i, j, xyz[i, j], float(res[i, j]), float(cost[i, j]), bool(type3.any()))


def nearer_other_side(y: ArrayLike, y_own: float, y_other: float) -> np.ndarray:
    """True where a world Y (mm) is nearer the other side's paw's lateral reference than the paw's own.

    The two front paws of a gallop are only 10-12 mm apart laterally (their references, tuning
    agouti-green-gallop seeds 1, 2 and brown-grey-gallop seed 1), less than twice the lateral tolerance, and
    in the swing both move to within 2-3 mm of each other: a camera pair of one side sees the far front paw
    next to the near one and its two blobs reconstruct consistently (residual 0.03-0.1 px) at the far paw's
    own point, inside the near paw's tolerance. Traced on agouti-green-gallop seed 1, frames 180-181: the
    left front paw took the right front paw's tip, 7 mm from its own reference and 5 mm from the right's;
    seed 2, frame 98: the right front pair at Y -15.1 (reference -23.5, left's -10.9). In those trials the
    true front paws stayed on their own side of the midline between the references (by 0.4-1.0 mm at the
    closest), and no correct front pair was nearer the other reference (closest: 0.5 mm inside its own).
    """
    y = np.asarray(y, float)
    return np.abs(y - y_other) < np.abs(y - y_own)


def placed_elsewhere(L2: np.ndarray, cand_a: ArrayLike, cand_b: ArrayLike, z_range: tuple[float, float],
                     res_ok: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the candidates of camera a and b that pair consistently (residual < res_ok) with a
    candidate of the other camera at a height no paw reaches: a distractor (the nose) seen by both.

    Such a candidate must not be taken as the one-camera view of a paw either.
    """
    na, nb = len(cand_a), len(cand_b)
    if na == 0 or nb == 0 or np.all(np.isinf(z_range)):
        return np.zeros(na, bool), np.zeros(nb, bool)
    uv = np.empty((na, nb, 2, 2))
    uv[:, :, 0] = np.asarray(cand_a)[:, None]
    uv[:, :, 1] = np.asarray(cand_b)[None, :]
    xyz, res, _ = reconstruct(L2, uv)
    bad = (res < res_ok) & ((xyz[..., 2] < z_range[0]) | (xyz[..., 2] > z_range[1]))
    return bad.any(axis=1), bad.any(axis=0)


def ray_point(L: np.ndarray, uv: ArrayLike, prior_xyz: ArrayLike) -> np.ndarray:
    """Point on camera L's back-projected ray through uv nearest to prior_xyz (mm)."""
    uv = undistort_cameras(L, uv)                 # a LensDLT's observed pixel -> the DLT's
    L = np.asarray(L, float)
    u, v = float(uv[0]), float(uv[1])
    A = np.array([[u * L[8] - L[0], u * L[9] - L[1], u * L[10] - L[2]],
                  [v * L[8] - L[4], v * L[9] - L[5], v * L[10] - L[6]]])
    b = np.array([L[3] - u, L[7] - v])
    d = np.cross(A[0], A[1])                      # ray direction
    x0 = np.linalg.lstsq(A, b, rcond=None)[0]      # a point on the ray
    d = d / np.linalg.norm(d)
    p = np.asarray(prior_xyz, float)
    return x0 + d * float(np.dot(p - x0, d))


def xyz_from_views(coefs: np.ndarray, cams: list[int], uvs: list, prior: np.ndarray | None) -> np.ndarray:
    """3D from one or two cameras' points (one camera: the point of its ray nearest ``prior``), else NaN."""
    if len(cams) >= 2:
        xyz, _, _ = reconstruct(coefs[cams], np.array(uvs)[None])
        return xyz[0]
    if len(cams) == 1 and prior is not None and np.all(np.isfinite(prior)):
        return ray_point(coefs[cams[0]], uvs[0], prior)
    return np.full(3, np.nan)


def is_swapped(front_xyz: ArrayLike, hind_xyz: ArrayLike, margin: float = 15.0, forward: float = 1.0) -> bool:
    """True when the front paw is behind the hind paw along world X by more than margin mm."""
    if not (np.all(np.isfinite(front_xyz)) and np.all(np.isfinite(hind_xyz))):
        return False
    return bool(forward * (hind_xyz[0] - front_xyz[0]) > margin)
