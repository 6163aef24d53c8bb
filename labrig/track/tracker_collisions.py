"""Collision and hidden-paw handling of the tracker (a mixin of labrig.track.tracker._Tracker).

Type II collisions (detection with hysteresis, the spline predictor through
them, the expected direction of front and hind paw), a paw hidden in both
cameras following its stride template, and front/hind swap detection. Kept
apart from the per-frame state machine so each stays readable; the methods
use the tracker's state (run, filters, templates, parameters).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.geometry.dlt import project, reconstruct
from labrig.conventions import PAWS, paw_is_front
from labrig.track import collisions as col
from labrig.track.splines import fit_best
from labrig.store.tracks import STATUS


class CollisionMixin:
    def _hidden_spline(self, n, cams, p, pred3, centre):
        """A paw hidden in both cameras follows its stride template, not the Kalman filter's line.

        The filter coasts on the velocity it had when the paw disappeared (a front paw
        hides at lift-off, then swings forward fast), the template knows the stride:
        fitted once per hiding on each camera's history before it (the same fit and
        gate as in type II), it centres the search windows, and the two cameras'
        spline points, reconstructed, re-place the filter (status predicted).
        """
        if self.coast[p] == 0:
            for c in cams:
                self.hspline.pop((c, p), None)
            return
        pts = []
        for c in cams:
            if (c, p) not in self.hspline:
                self.hspline[c, p] = self._fit_history(c, p, n - self.coast[p], self.p.hidden_spline_max_rms)
            got = self.hspline[c, p]
            if got is not None and (c, p) not in self.spline:
                sf, last = got
                centre[c, p] = sf.predict(n - last)[0]
                pts.append(centre[c, p])
        if len(pts) == 2:
            xyz, _, _ = reconstruct(self.L[cams], np.array(pts)[None])
            xyz = xyz[0]
            lat = self._lateral(p)
            if lat is not None and not abs(xyz[1] - lat[0]) <= lat[1]:
                # two spline points a little off each other reconstruct far off in depth
                # (short baseline): each camera's ray at the paw's lateral reference instead
                prior = self._anchored(p, pred3[p])
                xyz = np.mean([col.ray_point(self.L[c], uv, prior) for c, uv in zip(cams, pts)], axis=0)
            if np.all(np.isfinite(xyz)):
                self.kf3[p].x[:3] = xyz
                pred3[p] = xyz.copy()

    def _fit_history(self, c, p, end, max_rms):
        """(SplineFit, last history frame) of camera c's track of paw p before frame end, or None."""
        a = max(0, end - self.p.spline_history)
        hist = self.run.xy[a:end, c, p].astype(float)
        good = np.all(np.isfinite(hist), axis=1)
        k = len(good) - (np.argmin(good[::-1]) if not good.all() else len(good))
        # a correction says the track before it was wrong (the paw was lost): the
        # history starts at the latest one (the init frames are corrections too)
        fixed = np.flatnonzero(self.run.status[a:end, c, p] == STATUS["corrected"])
        if len(fixed):
            k = max(k, int(fixed[-1]))
        hist = hist[k:]
        if self.templates is None or len(hist) < 16:
            return None
        tpl = self.templates["front" if paw_is_front(PAWS[p]) else "hind"]
        sf = fit_best(tpl, hist[:, 0], hist[:, 1], tau=self.p.spline_tau)
        # Use the spline only when it explains the history: enough of a cycle seen
        # and a small residual (else the Kalman filter leads).
        if len(hist) >= 0.8 * sf.template.K / sf.f and sf.rms_u <= max_rms:
            return sf, end - 1
        return None

    def _expected_direction(self, n, cams, pf, ph, pred3, centre):
        """Type II: the front paw is at the end of its stance and lifts off forward, the hind paw lands.

        Front and hind paw of a side meet in the image when the front paw has been
        carried back by the belt and the hind paw swings forward to land behind it.
        A constant-velocity filter then carries the front paw on backwards and the
        hind paw on forwards, each into the other. Within the collision the front
        paw's predicted world-X velocity is clamped to >= 0 (it does not move
        backwards any more) and the hind paw's to <= 0 (it does not overtake it);
        prediction windows not taken over by the spline are re-centred.
        """
        for p, sign in ((pf, 1.0), (ph, -1.0)):
            kf = self.kf3[p]
            vx = kf.x[3]
            if sign * vx < 0:
                kf.x[0] -= vx; kf.x[3] = 0.0
                pred3[p] = kf.x[:3].copy()
                for c in cams:
                    if (c, p) not in self.spline:
                        centre[c, p] = project(self.L[c], pred3[p])

    def _collision(self, n, c, pf, ph, centre) -> bool:
        det = self.coll[c]
        was = det.active
        now = det.update(n, centre[c, pf], centre[c, ph])
        if now and not was:
            fitted = []
            for p in (pf, ph):
                self.spline.pop((c, p), None)
                got = self._fit_history(c, p, n, self.p.spline_max_rms)
                if got is not None:
                    self.spline[c, p] = got
                    fitted.append(PAWS[p])
            self.run.events.append(dict(frame=n, camera=self.src.camera_names[c], kind="collision_II_start",
                                        paws=[PAWS[pf], PAWS[ph]], detail={"spline": fitted}))
        elif was and not now:
            self.spline.pop((c, pf), None); self.spline.pop((c, ph), None)
            self.run.events.append(dict(frame=n, camera=self.src.camera_names[c], kind="collision_II_end",
                                        paws=[PAWS[pf], PAWS[ph]], detail={}))
        if now:
            for p in (pf, ph):
                if (c, p) in self.spline:
                    fitres, end = self.spline[c, p]
                    centre[c, p] = fitres.predict(n - end)[0]
        return now

    def _follow_splines(self, n, cams, pf, ph):
        """Type II: a spline that a seen paw contradicts is dropped, one it confirms is re-anchored.

        The fit at the collision's start fixes the stride phase from about one stride
        of history; a phase a few frames early predicts the lift-off before it happens,
        and the spline then runs away from the paw for the rest of the collision. While
        the collision lasts, a paw seen in both cameras (a pair, status detected) re-
        anchors its spline at the detection (the spline keeps its shape, the continuity
        offset restarts there); a detection farther than ``spline_follow_px`` from the
        spline says the phase is wrong, and the filter leads again (event spline_dropped).
        """
        g = self.p.spline_follow_px
        if g is None:
            return
        for p in (pf, ph):
            if not all(self.run.status[n, c, p] == STATUS["detected"] for c in cams):
                continue
            for c in cams:
                if (c, p) not in self.spline:
                    continue
                sf, end = self.spline[c, p]
                at = self.run.xy[n, c, p].astype(float)
                sp = sf.predict(n - end)[0]
                if float(np.hypot(*(at - sp))) > g:
                    del self.spline[c, p]
                    self.run.events.append(dict(frame=n, camera=self.src.camera_names[c], kind="spline_dropped",
                                                paws=[PAWS[p]], detail={"px": float(np.hypot(*(at - sp)))}))
                    continue
                moved = dataclasses.replace(sf, t_last=sf.t_last + (n - end), off_u=0.0, off_v=0.0)
                base = moved.predict(0)[0]
                self.spline[c, p] = (dataclasses.replace(moved, off_u=float(at[0] - base[0]),
                                                         off_v=float(at[1] - base[1])), n)

    def _check_swap(self, n, cams, pf, ph):
        if self.method == "slic2d":
            return
        fx, hx = self.run.xyz[n, pf].astype(float), self.run.xyz[n, ph].astype(float)
        if col.is_swapped(fx, hx, self.p.swap_margin_mm):
            self.kf3[pf], self.kf3[ph] = self.kf3[ph], self.kf3[pf]
            for arr in (self.run.xy, self.run.status, self.run.score):
                arr[n, :, [pf, ph]] = arr[n, :, [ph, pf]]
            self.run.xyz[n, [pf, ph]] = self.run.xyz[n, [ph, pf]]
            self.run.events.append(dict(frame=n, camera="", kind="swap", paws=[PAWS[pf], PAWS[ph]], detail={}))
