"""Priors of method full that the paper's tracker lacks (a mixin of labrig.track.tracker._Tracker).

* Lateral reference: a side camera cannot see depth (its ray runs across the
  belt, world Y), so each paw keeps a lateral reference; pairs far from it are
  not taken (``_lateral`` for labrig.track.collisions.choose_pair), a one-camera
  view is placed on its ray at the reference (``_anchored``), and the 3D filter
  is held within the tolerance (``_hold_lateral``).
* Far paws: candidates on the other side's paws, seen under the body, are
  dropped (``_drop_far_paws``).
"""
from __future__ import annotations

import numpy as np

from labrig.geometry.dlt import project
from labrig.track.detect import Candidates


class PriorsMixin:
    def _lateral(self, p):
        """(y_ref, tol) of paw p for the lateral gate, or None when it is off."""
        return (self.lat[p], self.p.lateral_tol_mm) if self.lat_on and p in self.lat else None

    def _anchored(self, p, xyz):
        """A prior for a one-camera view: xyz with its lateral coordinate at the paw's reference.

        A side camera's ray runs mostly across the belt (world Y): the point on it nearest
        a prior whose Y has drifted drifts with it, and the filter then runs away along
        the ray. The paw's lateral position changes slowly; its reference anchors the depth.
        """
        if not self.lat_on or p not in self.lat or xyz is None or not np.all(np.isfinite(xyz)):
            return xyz
        out = np.array(xyz, float)
        out[1] = self.lat[p]
        return out

    def _hold_lateral(self, p):
        """Keep paw p's filter within the lateral tolerance of its reference (no lateral run-away)."""
        lat = self._lateral(p)
        kf = self.kf3[p]
        if lat is None or not kf.initialised:
            return
        y, tol = lat
        if abs(kf.x[1] - y) > tol:
            kf.x[1] = y + np.clip(kf.x[1] - y, -tol, tol)
            kf.x[4] = 0.0

    def _drop_far_paws(self, n, cams, paws, cands, centre, pred3):
        """Drop candidates that are the other side's paws seen under the body.

        A paw hidden behind the chest leaves the far side's paw, visible under the
        belly, as the best blob of its colour in the window. Paired with the pair
        camera's (right) view of the paw it reconstructs at a plausible point, so
        the 3D rules do not see it; in the image it sits where the far paw's own
        filter projects. A candidate within ``far_paw_px`` of a far paw's projected
        prediction, and nearer to it than to this paw's, is not this paw.
        """
        g = self.p.far_paw_px
        pos = []                       # this frame's 3D where that side is done already, else the prediction
        for q in range(4):
            if q not in paws:
                x = self.run.xyz[n, q].astype(float)
                x = x if np.all(np.isfinite(x)) else pred3[q]
                if np.all(np.isfinite(x)):
                    pos.append(x)
        for c in cams:
            if not pos:
                break
            fuv = project(self.L[c], np.array(pos))
            for p in paws:
                cd = cands[c, p]
                if cd is None or not cd.n:
                    continue
                d_far = np.linalg.norm(cd.uv[:, None] - fuv[None], axis=-1).min(axis=1)
                d_own = np.linalg.norm(cd.uv - centre[c, p], axis=1)
                keep = ~((d_far < g) & (d_far < d_own))
                if not keep.all():
                    cands[c, p] = Candidates(cd.uv[keep], cd.score[keep], cd.colour[keep])
