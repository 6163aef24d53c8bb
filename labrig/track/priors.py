"""Priors of method full that the paper's tracker lacks: the lateral reference and the far-side paws.

* :class:`LateralPrior`: a side camera cannot see depth (its ray runs across
  the belt, world Y), so each paw keeps a lateral reference. Pairs far from it
  are not taken (:meth:`LateralPrior.gate`, for
  labrig.track.collisions.choose_pair), a one-camera view is placed on its ray
  at the reference (:meth:`LateralPrior.anchored`), and the 3D filter is held
  within the tolerance (:meth:`LateralPrior.hold`). The object owns the
  references: seeded from the initial two-camera positions, followed by a
  running mean of confident pairs.
* :func:`drop_far_paws`: candidates on the other side's paws, seen under the
  body, are dropped.
"""
from __future__ import annotations

import numpy as np

from labrig.geometry.dlt import project
from labrig.track.detect import Candidates
from labrig.track.kalman import KalmanCV

Vec = np.ndarray


class LateralPrior:
    """World-Y reference (mm) per paw, with a tolerance; ``enabled`` False makes every query a no-op."""

    def __init__(self, tol_mm: float | None, alpha: float, enabled: bool):
        self.tol_mm = tol_mm
        self.alpha = float(alpha)
        self.enabled = bool(enabled and tol_mm is not None)
        self.reference: dict[int, float] = {}

    def seed(self, paw: int, ys: Vec, fallback: float) -> None:
        """The reference of ``paw``: the median of its known world Y values, else ``fallback``."""
        ys = ys[np.isfinite(ys)]
        self.reference[paw] = float(np.median(ys)) if len(ys) else float(fallback)

    def gate(self, paw: int) -> tuple[float, float] | None:
        """(y_ref, tol) of the paw for the pair gate, or None when the prior is off."""
        return (self.reference[paw], self.tol_mm) if self.enabled and paw in self.reference else None

    def anchored(self, paw: int, xyz: Vec | None) -> Vec | None:
        """A prior for a one-camera view: xyz with its lateral coordinate at the paw's reference.

        A side camera's ray runs mostly across the belt (world Y): the point on it nearest
        a prior whose Y has drifted drifts with it, and the filter then runs away along
        the ray. The paw's lateral position changes slowly; its reference anchors the depth.
        """
        if not self.enabled or paw not in self.reference or xyz is None or not np.all(np.isfinite(xyz)):
            return xyz
        out = np.array(xyz, float)
        out[1] = self.reference[paw]
        return out

    def follow(self, paw: int, y: float) -> None:
        """A confident pair at world Y ``y``: the reference moves a step ``alpha`` towards it."""
        if self.enabled:
            self.reference[paw] += self.alpha * (float(y) - self.reference[paw])

    def hold(self, paw: int, kf: KalmanCV) -> None:
        """Keep the paw's 3D filter within the tolerance of its reference (no lateral run-away)."""
        lat = self.gate(paw)
        if lat is None or not kf.initialised:
            return
        y, tol = lat
        if abs(kf.x[1] - y) > tol:
            kf.x[1] = y + np.clip(kf.x[1] - y, -tol, tol)
            kf.x[4] = 0.0


def drop_far_paws(coefs: np.ndarray, cams: list[int], paws: tuple[int, ...], cands: dict,
                  centre: dict, far_xyz: list[Vec], far_px: float) -> None:
    """Drop (in ``cands``) candidates that are the other side's paws seen under the body.

    A paw hidden behind the chest leaves the far side's paw, visible under the
    belly, as the best blob of its colour in the window. Paired with the pair
    camera's (right) view of the paw it reconstructs at a plausible point, so
    the 3D rules do not see it; in the image it sits where the far paw's own
    filter projects. A candidate within ``far_px`` of a far paw's projected
    position (``far_xyz``), and nearer to it than to this paw's window centre,
    is not this paw.
    """
    if not far_xyz:
        return
    for cam in cams:
        far_uv = project(coefs[cam], np.array(far_xyz))
        for paw in paws:
            cd = cands[cam, paw]
            if cd is None or not cd.n:
                continue
            d_far = np.linalg.norm(cd.uv[:, None] - far_uv[None], axis=-1).min(axis=1)
            d_own = np.linalg.norm(cd.uv - centre[cam, paw], axis=1)
            keep = ~((d_far < far_px) & (d_far < d_own))
            if not keep.all():
                cands[cam, paw] = Candidates(cd.uv[keep], cd.score[keep], cd.colour[keep])
