"""The stride-template guide of method full: through type II collisions and while a paw is hidden.

:class:`SplineGuide` owns the type II collision detector of every camera, the
spline fitted per (camera, paw) when a collision begins, and the spline a paw
hidden in both cameras follows. The tracker asks it, per frame and side, where
to centre each window (:meth:`collision`, :meth:`expected_direction`,
:meth:`hidden`) and tells it what was seen (:meth:`follow`). It reads the
run's history (the 2D track before a collision or a hiding) and records its
events in the run; everything else it keeps to itself.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.geometry.dlt import project, reconstruct
from labrig.conventions import PAWS, paw_is_front
from labrig.track import collisions as col
from labrig.track.kalman import KalmanCV
from labrig.track.partner import partner_point, swing_partner
from labrig.track.params import TrackParams
from labrig.track.priors import LateralPrior
from labrig.track.splines import SplineFit, fit_best
from labrig.track.stride import StrideRepeat, stride_repeat
from labrig.store.tracks import STATUS, TrackingRun

Fitted = tuple[SplineFit, int]          # the fit and the last history frame it was fitted on
HiddenFit = tuple[SplineFit | StrideRepeat, int]   # ... or the paw's own stride repeated
STRIDE_MIN_FRAMES = 12                  # a stride is at least this many frames (250 Hz: a mouse at <= 20 Hz)
Key = tuple[int, int]                   # (camera index, paw index)
PARTNER_STEP_MM = 10.0                  # a partner paw moving more than this in a frame (2.5 m/s) has jumped


class SplineGuide:
    def __init__(self, params: TrackParams, templates: dict | None, coefs: np.ndarray, camera_names: list[str]):
        self.params = params
        self.templates = templates
        self.coefs = coefs
        self.camera_names = camera_names
        self.detectors = {cam: col.TypeIIDetector(params.collision_threshold, params.collision_hysteresis,
                                                  params.start_frame_collision) for cam in range(len(camera_names))}
        self.type2: dict[Key, Fitted] = {}          # spline of a paw while its camera sees a type II collision
        self.hidden_fits: dict[Key, HiddenFit | None] = {}   # spline of a paw hidden in both cameras
        self.partners: dict[int, int | None] = {}            # the paw a hidden paw swings with (labrig.track.partner)

    # -- fitting ---------------------------------------------------------------------------------
    @staticmethod
    def _history(run: TrackingRun, cam: int, paw: int, end: int, length: int) -> np.ndarray:
        """Camera cam's track of paw over the up to ``length`` frames before frame end: its last unbroken
        stretch of positions, from the latest correction on."""
        a = max(0, end - length)
        hist = run.xy[a:end, cam, paw].astype(float)
        good = np.all(np.isfinite(hist), axis=1)
        k = len(good) - (np.argmin(good[::-1]) if not good.all() else len(good))
        # a correction says the track before it was wrong (the paw was lost): the
        # history starts at the latest one (the init frames are corrections too)
        fixed = np.flatnonzero(run.status[a:end, cam, paw] == STATUS["corrected"])
        if len(fixed):
            k = max(k, int(fixed[-1]))
        return hist[k:]

    def fit_history(self, run: TrackingRun, cam: int, paw: int, end: int, max_rms: float) -> Fitted | None:
        """(SplineFit, last history frame) of camera cam's track of paw before frame end, or None."""
        hist = self._history(run, cam, paw, end, self.params.spline_history)
        if self.templates is None or len(hist) < 16:
            return None
        tpl = self.templates["front" if paw_is_front(PAWS[paw]) else "hind"]
        sf = fit_best(tpl, hist[:, 0], hist[:, 1], tau=self.params.spline_tau)
        # Use the spline only when it explains the history: enough of a cycle seen
        # and a small residual (else the Kalman filter leads).
        if len(hist) >= 0.8 * sf.template.K / sf.f and sf.rms_u <= max_rms:
            return sf, end - 1
        return None

    # -- type II ---------------------------------------------------------------------------------
    def collision(self, run: TrackingRun, n: int, cam: int, front: int, hind: int, centre: dict) -> bool:
        """Update camera cam's type II state at frame n; in a collision, fitted splines centre the windows."""
        det = self.detectors[cam]
        was = det.active
        now = det.update(n, centre[cam, front], centre[cam, hind])
        if now and not was:
            fitted = []
            for paw in (front, hind):
                self.type2.pop((cam, paw), None)
                got = self.fit_history(run, cam, paw, n, self.params.spline_max_rms)
                if got is not None:
                    self.type2[cam, paw] = got
                    fitted.append(PAWS[paw])
            run.events.append(dict(frame=n, camera=self.camera_names[cam], kind="collision_II_start",
                                   paws=[PAWS[front], PAWS[hind]], detail={"spline": fitted}))
        elif was and not now:
            self.type2.pop((cam, front), None); self.type2.pop((cam, hind), None)
            run.events.append(dict(frame=n, camera=self.camera_names[cam], kind="collision_II_end",
                                   paws=[PAWS[front], PAWS[hind]], detail={}))
        if now:
            for paw in (front, hind):
                if (cam, paw) in self.type2:
                    fitres, end = self.type2[cam, paw]
                    centre[cam, paw] = fitres.predict(n - end)[0]
        return now

    def expected_direction(self, cams: list[int], front: int, hind: int, filters: dict[int, KalmanCV],
                           pred3: dict, centre: dict) -> None:
        """Type II: the front paw is at the end of its stance and lifts off forward, the hind paw lands.

        Front and hind paw of a side meet in the image when the front paw has been
        carried back by the belt and the hind paw swings forward to land behind it.
        A constant-velocity filter then carries the front paw on backwards and the
        hind paw on forwards, each into the other. Within the collision the front
        paw's predicted world-X velocity is clamped to >= 0 (it does not move
        backwards any more) and the hind paw's to <= 0 (it does not overtake it);
        prediction windows not taken over by the spline are re-centred.
        """
        for paw, sign in ((front, 1.0), (hind, -1.0)):
            kf = filters[paw]
            vx = kf.x[3]
            if sign * vx < 0:
                kf.x[0] -= vx; kf.x[3] = 0.0
                pred3[paw] = kf.x[:3].copy()
                for cam in cams:
                    if (cam, paw) not in self.type2:
                        centre[cam, paw] = project(self.coefs[cam], pred3[paw])

    def follow(self, run: TrackingRun, n: int, cams: list[int], front: int, hind: int) -> None:
        """Type II: a spline that a seen paw contradicts is dropped, one it confirms is re-anchored.

        The fit at the collision's start fixes the stride phase from about one stride
        of history; a phase a few frames early predicts the lift-off before it happens,
        and the spline then runs away from the paw for the rest of the collision. While
        the collision lasts, a paw seen in both cameras (a pair, status detected) re-
        anchors its spline at the detection (the spline keeps its shape, the continuity
        offset restarts there); a detection farther than ``spline_follow_px`` from the
        spline says the phase is wrong, and the filter leads again (event spline_dropped).
        """
        gate = self.params.spline_follow_px
        if gate is None:
            return
        for paw in (front, hind):
            if not all(run.status[n, cam, paw] == STATUS["detected"] for cam in cams):
                continue
            for cam in cams:
                if (cam, paw) not in self.type2:
                    continue
                sf, end = self.type2[cam, paw]
                at = run.xy[n, cam, paw].astype(float)
                sp = sf.predict(n - end)[0]
                if float(np.hypot(*(at - sp))) > gate:
                    del self.type2[cam, paw]
                    run.events.append(dict(frame=n, camera=self.camera_names[cam], kind="spline_dropped",
                                           paws=[PAWS[paw]], detail={"px": float(np.hypot(*(at - sp)))}))
                    continue
                moved = dataclasses.replace(sf, t_last=sf.t_last + (n - end), off_u=0.0, off_v=0.0)
                base = moved.predict(0)[0]
                self.type2[cam, paw] = (dataclasses.replace(moved, off_u=float(at[0] - base[0]),
                                                            off_v=float(at[1] - base[1])), n)

    # -- hidden in both cameras ------------------------------------------------------------------
    def _own_stride(self, run: TrackingRun, cam: int, paw: int, end: int) -> HiddenFit | None:
        """(the paw's own last stride, last history frame) when its track before frame end repeats (params
        ``hidden_stride_rms``; labrig.track.stride), else None."""
        if self.params.hidden_stride_rms is None:
            return None
        hist = self._history(run, cam, paw, end, self.params.hidden_stride_history)
        got = stride_repeat(hist, STRIDE_MIN_FRAMES, self.params.hidden_stride_rms, horizon=self.params.fill_gap_frames)
        return None if got is None else (got, end - 1)

    def _template_fit(self, run: TrackingRun, n: int, cam: int, paw: int, end: int) -> Fitted | None:
        """The stride template fitted on camera cam's track before frame end, or None when it does not fit, or
        when the history is shorter than ``spline_history`` frames (the trial's first stride, or after a
        correction) and the template's step into frame n differs from the track's last step by more than
        ``hidden_template_px`` px (per frame). Traced on tuning agouti-green-gallop seed 1, frames 21-31 (the
        first stride): the right front paw hides at lift-off and the template fitted on 20 frames took a
        26-frame period (the gallop's is longer): its step was 16-19 px per frame against the last seen 3-7
        (the truth's 4-7), the paw 4.7 mm ahead in the first hidden frame and 12 mm by the sixth; found again
        5 frames after it showed, while the left front paw's track took its blob (seen under the body in the
        left cameras). With a full history the template is not checked: checked on every history, labrig
        demo's trial lost its left hind paw from frame 83 (tests/track/test_merged_paws.py)."""
        got = self.fit_history(run, cam, paw, end, self.params.hidden_spline_max_rms)
        tol = self.params.hidden_template_px
        if got is None or tol is None:
            return got
        sf, last = got
        seen = run.xy[last - 1:last + 1, cam, paw].astype(float)
        if last < 1 or not np.all(np.isfinite(seen)) or \
                len(self._history(run, cam, paw, end, self.params.spline_history)) >= self.params.spline_history:
            return got                   # a full history fixes the template's period
        k = n - last
        step = sf.predict(k)[0] - sf.predict(k - 1)[0]
        return got if float(np.hypot(*(step - (seen[1] - seen[0])))) <= tol else None

    def hidden(self, run: TrackingRun, n: int, cams: list[int], paw: int, coasting: int, kf: KalmanCV,
               lateral: LateralPrior, pred3: dict, centre: dict, coasting_all: dict[int, int] | None = None) -> None:
        """A paw hidden in both cameras follows its own stride, the paw it swings with, or its stride template,
        not the Kalman filter's line.

        The filter coasts on the velocity it had when the paw disappeared (a front paw
        hides at lift-off, then swings forward fast). In each camera, the paw's own last
        stride when its track repeats (labrig.track.stride); when it does not in both
        cameras, the paw that swings with it (labrig.track.partner; ``coasting_all``: every
        paw's coasting count, None: not used); else the template, fitted once per hiding on
        each camera's history before it (the same fit and gate as in type II). The points
        centre the search windows, and the two cameras' points, reconstructed, re-place the
        filter (status predicted). ``coasting``: frames the paw has been seen in neither camera.
        """
        if coasting == 0:
            for cam in cams:
                self.hidden_fits.pop((cam, paw), None)
            self.partners.pop(paw, None)
            return
        for cam in cams:
            if (cam, paw) not in self.hidden_fits:
                self.hidden_fits[cam, paw] = self._own_stride(run, cam, paw, n - coasting) or \
                    self._template_fit(run, n, cam, paw, n - coasting)
        own = all(self.hidden_fits[cam, paw] is not None and isinstance(self.hidden_fits[cam, paw][0], StrideRepeat)
                  for cam in cams)
        if not own and coasting_all is not None and self._follow_partner(run, n, cams, paw, coasting, coasting_all,
                                                                          kf, pred3, centre):
            return
        pts = []
        for cam in cams:
            got = self.hidden_fits[cam, paw]
            if got is not None and (cam, paw) not in self.type2:
                sf, last = got
                centre[cam, paw] = sf.predict(n - last)[0]
                pts.append(centre[cam, paw])
        if len(pts) == 2:
            xyz, _, _ = reconstruct(self.coefs[cams], np.array(pts)[None])
            xyz = xyz[0]
            lat = lateral.gate(paw)
            if lat is not None and not abs(xyz[1] - lat[0]) <= lat[1]:
                # two spline points a little off each other reconstruct far off in depth
                # (short baseline): each camera's ray at the paw's lateral reference instead
                prior = lateral.anchored(paw, pred3[paw])
                xyz = np.mean([col.ray_point(self.coefs[cam], uv, prior) for cam, uv in zip(cams, pts)], axis=0)
            if np.all(np.isfinite(xyz)):
                kf.x[:3] = xyz
                pred3[paw] = xyz.copy()

    def _follow_partner(self, run: TrackingRun, n: int, cams: list[int], paw: int, coasting: int,
                        coasting_all: dict[int, int], kf: KalmanCV, pred3: dict, centre: dict) -> bool:
        """The hidden paw placed where the paw it swings with has moved it (labrig.track.partner); False when
        it has no partner, or the partner is not tracked at this frame."""
        if self.params.hidden_partner_mm is None:
            return False
        last = n - coasting - 1                                   # the paw's last frame seen in a camera
        if paw not in self.partners:
            # a partner's velocity is judged from two frames it was found in both its cameras (its side's two)
            st = run.status[max(last - 1, 0):last + 1]
            both = np.isin(st, (STATUS["detected"], STATUS["corrected"])).sum(axis=(0, 1)) >= 2 * len(st)
            seen = [q for q in range(4) if q != paw and not coasting_all[q] and both[q]]
            self.partners[paw] = swing_partner(run.xyz, paw, last, seen, self.params.hidden_partner_mm)
        q = self.partners[paw]
        if q is None or coasting_all[q]:
            return False
        now = run.xyz[n, q].astype(float)                         # resolved at this frame (the other side)
        now = now if np.all(np.isfinite(now)) else pred3[q]
        path = np.concatenate([run.xyz[last:n, q].astype(float), np.asarray(now, float)[None]]) if now is not None \
            else np.full((2, 3), np.nan)
        if not np.max(np.linalg.norm(np.diff(path, axis=0), axis=1)) <= PARTNER_STEP_MM:
            self.partners[paw] = None                             # the partner's track jumped (a swap): not used
            return False
        xyz = partner_point(run.xyz, paw, last, q, now, self.params.z_range)
        if xyz is None:
            return False
        for cam in cams:
            if (cam, paw) not in self.type2:
                centre[cam, paw] = project(self.coefs[cam], xyz)
        kf.x[:3] = xyz
        pred3[paw] = xyz.copy()
        return True
