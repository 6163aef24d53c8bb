"""The tracker's per-frame state machine (used by labrig.track.pipeline.track_trial).

Algorithms 1-3 of the paper per frame and side: predict with the side's 3D
Kalman filter per paw (or, for method ``slic2d``, a 2D filter per camera),
project into both cameras, detect candidates (labrig.track.detect), pick the
pair of candidates that reconstructs best (type III guard), bridge a paw one
camera cannot see from the other camera's ray (remapped), coast on the
prediction when neither sees it (predicted; lost after ``max_coast``). With
method ``full``, a type II collision switches the camera's prediction to the
fitted spline and the fusion weights to Algorithm 4's (copies), and a paw
seen again after a short gap is interpolated back over it (labrig.track.gaps).
Corrections (rows of later frames) replace detections at their frame and
re-seed the filters. A run can resume from a saved run at ``from_frame``.
Also in ``full``: a lateral (world Y) reference per paw gates pairs, anchors
one-camera views and holds the 3D filter (a side camera cannot see depth);
candidates on the other side's paws are dropped; at the end the 2D tracks are
smoothed (labrig.track.smooth) and their 3D recomputed.
"""
from __future__ import annotations

import time

import numpy as np

from labrig import __version__
from labrig.geometry.dlt import project, reconstruct
from labrig.conventions import PAWS, paw_is_front, paw_side
from labrig.errors import TrackingError
from labrig.store.tracks import STATUS, TrackingRun
from labrig.track import collisions as col
from labrig.track import features as ft
from labrig.track.detect import EMPTY, detect, reference_colour
from labrig.track.fusion import adjust_weights
from labrig.track.init import Points, check_complete
from labrig.track.kalman import KalmanCV
from labrig.track.params import TrackParams
from labrig.track.superpixels import make_superpixels
from labrig.track.tracker_collisions import CollisionMixin
from labrig.track.tracker_post import PostMixin
from labrig.track.tracker_priors import PriorsMixin

S = STATUS


class _Tracker(CollisionMixin, PriorsMixin, PostMixin):
    def __init__(self, src, method, params: TrackParams, templates):
        if src.calibration is None:
            raise TrackingError("the trial has no calibration: attach one (labrig calibrate) before tracking")
        self.src, self.method, self.p = src, method, params
        self.L = np.asarray(src.calibration.coefs, float)
        if self.L.shape[0] != len(src.camera_names):
            raise TrackingError(f"calibration has {self.L.shape[0]} cameras, the trial {len(src.camera_names)}")
        self.pairs = {}
        for side in ("right", "left"):
            cams = [c for c, s in enumerate(src.camera_sides) if s == side]
            if len(cams) != 2:
                raise TrackingError(f"the {side} side needs exactly 2 cameras, the trial has {len(cams)}")
            self.pairs[side] = cams
        self.side_paws = {s: [p for p, n in enumerate(PAWS) if paw_side(n) == s] for s in self.pairs}
        self.sp = make_superpixels(params.superpixels)
        self.templates = templates
        F, C = src.n_frames, len(src.camera_names)
        self.run = TrackingRun.empty(F, C, method=method, camera_names=src.camera_names,
                                     labrig_version=__version__)
        self.kf3 = {p: KalmanCV(3, params.kf_process_mm, params.kf_measurement_mm) for p in range(4)}
        self.kf2 = {(c, p): KalmanCV(2, params.kf2d_process_px, params.kf2d_measurement_px)
                    for s, cams in self.pairs.items() for c in cams for p in self.side_paws[s]}
        self.ref0, self.prev, self.forward = {}, {}, {}
        self.coast = dict.fromkeys(range(4), 0)
        self.coll = {c: col.TypeIIDetector(params.collision_threshold, params.collision_hysteresis,
                                           params.start_frame_collision) for c in range(C)}
        self.spline = {}
        self.hspline = {}                                  # full: spline of a paw hidden in both cameras
        self.lat = {}                                      # full: lateral (world Y) reference per paw, mm
        self.lat_on = method == "full" and params.lateral_tol_mm is not None
        self.io_s = 0.0
        self._smoothed_to = 0                              # full: frames before this are smoothed (finish_run)
        self._gap_kinds = (S["predicted"], S["remapped"]) if params.fill_remapped else (S["predicted"],)

    # -- helpers ---------------------------------------------------------------------------------
    def crop_fn(self, c, n):
        def fn(x0, y0, x1, y1):
            t = time.perf_counter()
            out = self.src.crop(c, n, x0, y0, x1, y1)
            self.io_s += time.perf_counter() - t
            return out
        return fn

    def _xyz_from(self, cams, uvs, prior):
        """3D from one or two cameras' points (one camera: the ray point nearest the prior)."""
        if len(cams) >= 2:
            xyz, _, _ = reconstruct(self.L[cams], np.array(uvs)[None])
            return xyz[0]
        if len(cams) == 1 and prior is not None and np.all(np.isfinite(prior)):
            return col.ray_point(self.L[cams[0]], uvs[0], prior)
        return np.full(3, np.nan)

    # -- initialisation / resume -----------------------------------------------------------------
    def initialise(self, init: Points, first: int):
        check_complete(init, first, self.src.camera_sides)
        P = self.p
        for f in sorted({k[0] for k in init.rows}):
            for (c, p), xy in init.at(f).items():
                fn = self.crop_fn(c, f)
                colour, xy2 = reference_colour(fn, xy, params=P, superpixels=self.sp, size=self.src.size,
                                               snap=P.snap)
                if colour is None:
                    raise TrackingError(f"camera {self.src.camera_names[c]} has no frame {f}: initialise "
                                        "on a frame every camera recorded")
                if f == first:
                    self.ref0[c, p] = self.prev[c, p] = colour
                self.run.xy[f, c, p] = xy2
                self.run.status[f, c, p] = S["corrected"]
        self._colour_consensus()
        last = max(k[0] for k in init.rows)
        for side, cams in self.pairs.items():
            for p in self.side_paws[side]:
                self._seed_from_run(p, cams, last)
            for c in cams:
                xyz = self.run.xyz[first, self.side_paws[side][0]].astype(float)
                du = project(self.L[c], xyz + [10.0, 0, 0])[0] - project(self.L[c], xyz)[0]
                self.forward[c] = 1.0 if du >= 0 else -1.0
        for f in range(first, last + 1):
            self._finish_frame(f)
        return last + 1

    def _colour_consensus(self):
        """Replace a clicked colour that disagrees with the other paws' by their median.

        The four paws of an animal share one colour; a click on a paw hidden by the
        body (or the leg) in the first frame gives the occluder's colour, and the
        tracker would then follow the occluder for ever. With 8 clicks the median is
        the paws' colour unless most of them are hidden.
        """
        if len(self.ref0) < 3:
            return
        keys = list(self.ref0)
        cols = np.array([self.ref0[k] for k in keys], float)
        ang = cols[:, 1] * (2 * np.pi / 180.0)
        med_h = (np.arctan2(np.median(np.sin(ang)), np.median(np.cos(ang))) * 180.0 / (2 * np.pi)) % 180.0
        med = (float(np.median(cols[:, 0])), float(med_h), float(np.median(cols[:, 2])))
        P = self.p
        for k, col3 in zip(keys, cols):
            off = (ft.hue_diff(col3[1], med[1]) > 0.5 * P.hue_tol or abs(col3[2] - med[2]) > 0.5 * P.red_tol
                   or abs(col3[0] - med[0]) > 0.5 * P.green_tol)
            if off:
                self.ref0[k] = self.prev[k] = med
                self.run.events.append(dict(frame=0, camera=self.src.camera_names[k[0]], kind="init_colour",
                                            paws=[PAWS[k[1]]], detail={"clicked": [float(x) for x in col3],
                                                                       "used": list(med)}))

    def _seed_from_run(self, p, cams, n):
        """Seed paw p's filters from the run's positions at frames n (and n - 1 for the velocity)."""
        xyz = {}
        for f in (n - 1, n):
            if f < 0:
                continue
            saved = self.run.xyz[f, p].astype(float)
            uv = self.run.xy[f, cams, p].astype(float)
            if np.all(np.isfinite(saved)):
                xyz[f] = saved
            elif np.all(np.isfinite(uv)):
                xyz[f] = self._xyz_from(cams, list(uv), None)
                self.run.xyz[f, p] = xyz[f]
        if n not in xyz or not np.all(np.isfinite(xyz[n])):
            raise TrackingError(f"cannot seed {PAWS[p]} at frame {n}: it needs a position in both cameras "
                                f"{', '.join(self.src.camera_names[c] for c in cams)}")
        vel = xyz[n] - xyz[n - 1] if (n - 1) in xyz and np.all(np.isfinite(xyz[n - 1])) else None
        self.kf3[p].seed(xyz[n], vel)
        ys = self.run.xyz[max(0, n - 50):n + 1, p, 1].astype(float)
        ys = ys[np.isfinite(ys)]
        self.lat[p] = float(np.median(ys)) if len(ys) else float(xyz[n][1])
        for c in cams:
            a = self.run.xy[n, c, p].astype(float)
            b = self.run.xy[n - 1, c, p].astype(float) if n >= 1 else a
            self.kf2[c, p].seed(a, a - b if np.all(np.isfinite(b)) else None)

    def resume(self, prior: TrackingRun, frame: int, init: Points | None, first: int):
        if not 2 <= frame < self.src.n_frames:
            raise TrackingError(f"--from-frame {frame} must be in 2..{self.src.n_frames - 1}")
        if prior.xy.shape != self.run.xy.shape:
            raise TrackingError(f"saved run has shape {prior.xy.shape}, this trial {self.run.xy.shape}")
        for name in ("xy", "status", "score", "xyz", "residual", "reproj"):
            getattr(self.run, name)[:frame] = getattr(prior, name)[:frame]
        self.run.events = [e for e in prior.events if e.get("frame", 0) < frame]
        refs = prior.params.get("reference_colours")
        if refs:
            for key, col3 in refs.items():
                c, p = map(int, key.split(","))
                self.ref0[c, p] = self.prev[c, p] = tuple(col3)
            self.forward = {int(k): float(v) for k, v in prior.params.get("forward", {}).items()}
        elif init is not None:
            self.initialise(init, first)
        else:
            raise TrackingError("saved run has no reference colours; give the init file to resume")
        for side, cams in self.pairs.items():
            for p in self.side_paws[side]:
                self._seed_from_run(p, cams, frame - 1)
        return frame

    # -- one frame ---------------------------------------------------------------------------------
    def step(self, n: int, given: dict):
        P = self.p
        three_d = self.method != "slic2d"
        pred3 = {p: (self.kf3[p].predict() if three_d else None) for p in range(4)}
        for side, cams in self.pairs.items():
            pf, ph = self.side_paws[side]
            centre = {}
            for c in cams:
                for p in (pf, ph):
                    centre[c, p] = (project(self.L[c], pred3[p]) if three_d else self.kf2[c, p].predict())
            colliding = {c: False for c in cams}
            if self.method == "full":
                for c in cams:
                    colliding[c] = self._collision(n, c, pf, ph, centre)
                if any(colliding.values()) and self.p.collision_direction:
                    self._expected_direction(n, cams, pf, ph, pred3, centre)
                if self.templates is not None and self.p.hidden_spline:
                    for p in (pf, ph):
                        self._hidden_spline(n, cams, p, pred3, centre)
            cands = {}
            for c in cams:
                for p in (pf, ph):
                    front = paw_is_front(PAWS[p])
                    w = P.weights_front if front else P.weights_hind
                    nseg = P.n_segments(2 * P.window_x + 1, 2 * P.window_y + 1, *self.src.size)
                    if colliding[c]:
                        if P.adjust_weights:
                            w = adjust_weights(w, front)
                        if front:
                            nseg = int(round(nseg * P.collision_segments))
                    cands[c, p] = detect(self.crop_fn(c, n), centre[c, p], self.ref0[c, p], self.prev[c, p], w,
                                         params=P, superpixels=self.sp, size=self.src.size,
                                         forward=self.forward[c], n_segments=nseg)
            if self.method == "full" and self.p.far_paw_px is not None:
                self._drop_far_paws(n, cams, (pf, ph), cands, centre, pred3)
            if three_d:
                ctx = {}
                for p in (pf, ph):
                    other = next(q for q in range(4) if q != p and paw_is_front(PAWS[q]) == paw_is_front(PAWS[p])
                                 and paw_side(PAWS[q]) != side)
                    mate = ph if p == pf else pf
                    diag = next(q for q in range(4) if q not in (p, other, mate))
                    ctx[p] = (pred3[p], pred3[other], (pred3[mate], pred3[diag]))
                choice = {p: self._choose(cams, p, cands, *ctx[p], colliding) for p in (pf, ph)}
                cf, chh = choice[pf], choice[ph]
                if cf is not None and chh is not None and \
                        np.linalg.norm(cf.xyz - chh.xyz) < self.p.exclusive_mm:
                    # both paws chose the same blob: the worse fit yields and chooses again without it
                    loser, winner = (pf, ph) if cf.cost > chh.cost else (ph, pf)
                    choice[loser] = self._choose(cams, loser, cands, *ctx[loser], colliding,
                                                 exclude=(choice[winner].xyz,))
                for p in (pf, ph):
                    self._resolve3d(n, cams, p, cands, centre, *ctx[p], choice[p], given)
            else:
                for p in (pf, ph):
                    self._resolve2d(n, cams, p, cands, centre, given)
            self._check_swap(n, cams, pf, ph)
            if self.method == "full":                                    # the ablations stay the paper's
                self._follow_splines(n, cams, pf, ph)
                self._fill_gaps(n, cams, (pf, ph))
        self._finish_frame(n)

    def _accept(self, n, c, p, cand, k, status=S["detected"]):
        self.run.xy[n, c, p] = cand.uv[k]
        self.run.score[n, c, p] = cand.score[k]
        self.run.status[n, c, p] = status
        self.prev[c, p] = tuple(cand.colour[k])

    def _choose(self, cams, p, cands, pred, other_pred, rest, colliding, exclude=()):
        a, b = cams
        ca = cands[a, p] if cands[a, p] is not None else EMPTY
        cb = cands[b, p] if cands[b, p] is not None else EMPTY
        front = paw_is_front(PAWS[p])
        return col.choose_pair(self.L[[a, b]], ca.uv, cb.uv, ca.score, cb.score, pred_xyz=pred,
                               other_xyz=other_pred, rivals=(other_pred, *rest),
                               gate_mm=self.p.gate_mm + self.p.gate_growth_mm * self.coast[p],
                               expected_dir=(1.0 if front and (colliding[a] or colliding[b]) else None),
                               res_tol=self.p.res_tol, res_max=self.p.res_max,
                               other_min_mm=self.p.type3_other_mm, pred_tol_mm=self.p.pred_tol_mm,
                               exclude=exclude, exclude_mm=self.p.exclusive_mm,
                               z_range=self.p.z_range, lateral=self._lateral(p))

    def _resolve3d(self, n, cams, p, cands, centre, pred, other_pred, rest, choice, given):
        a, b = cams
        run = self.run
        ca = cands[a, p] if cands[a, p] is not None else EMPTY
        cb = cands[b, p] if cands[b, p] is not None else EMPTY
        fixed = {c: given[c, p] for c in cams if (c, p) in given}
        xyz = None
        if fixed:
            for c, xy in fixed.items():
                run.xy[n, c, p] = xy; run.status[n, c, p] = S["corrected"]
            rest = [c for c in cams if c not in fixed and cands[c, p] is not None and cands[c, p].n]
            for c in rest:
                self._accept(n, c, p, cands[c, p], 0)
            use = list(fixed) + rest
            xyz = self._xyz_from(use, [run.xy[n, c, p] for c in use], pred)
            self.kf3[p].seed(xyz, self.kf3[p].velocity)
            self.coast[p] = 0
        else:
            if choice is not None:
                self._accept(n, a, p, ca, choice.i); self._accept(n, b, p, cb, choice.j)
                xyz = choice.xyz
                if choice.type3:
                    run.events.append(dict(frame=n, camera="", kind="collision_III", paws=[PAWS[p]],
                                           detail={"residual": choice.residual}))
            else:
                seen = []
                prior = self._anchored(p, pred)
                away = col.placed_elsewhere(self.L[[a, b]], ca.uv, cb.uv, self.p.z_range, self.p.res_tol)
                for c, cd, bad in ((a, ca, away[0]), (b, cb, away[1])):
                    for k in range(cd.n):
                        if bad[k]:
                            continue
                        d_own = float(np.hypot(*(cd.uv[k] - centre[c, p])))
                        d_rival = min(float(np.hypot(*(cd.uv[k] - project(self.L[c], r))))
                                      for r in (other_pred, *rest))
                        # one camera alone is weaker evidence: it must be near its own prediction
                        # and nearer than any other paw's (else it is the paw hiding this one)
                        if d_own < d_rival and d_own <= self.p.single_gate_px + 3.0 * self.coast[p]:
                            # its ray must pass near the 3D prediction, at a height a paw can be at
                            rp = col.ray_point(self.L[c], cd.uv[k], prior)
                            if np.linalg.norm(rp - prior) <= self.p.single_gate_mm + self.p.gate_growth_mm * \
                                    self.coast[p] and self.p.z_range[0] <= rp[2] <= self.p.z_range[1]:
                                seen.append((d_own, c, cd, k))
                        break                      # only the camera's best candidate not placed elsewhere
                if seen:
                    _, c, cd, k = min(seen, key=lambda t: t[0])
                    self._accept(n, c, p, cd, k)
                    xyz = col.ray_point(self.L[c], cd.uv[k], prior)
                    o = b if c == a else a
                    if cands[o, p] is not None:
                        run.xy[n, o, p] = project(self.L[o], xyz)
                        run.status[n, o, p] = S["remapped"]
            if xyz is not None:
                self.kf3[p].update(xyz)
                self.coast[p] = 0
                if choice is not None and self.lat_on and not choice.type3 and choice.residual <= self.p.res_tol:
                    self.lat[p] += self.p.lateral_alpha * (float(xyz[1]) - self.lat[p])
            else:
                self.coast[p] += 1
                self.kf3[p].x[3:] *= self.p.coast_damping      # a hidden paw slows down, it does not fly on
                xyz = pred
                for c in cams:
                    if cands[c, p] is not None:
                        run.xy[n, c, p] = centre[c, p]
                        run.status[n, c, p] = S["predicted"]
        self._hold_lateral(p)
        run.xyz[n, p] = xyz
        for c in cams:
            if cands[c, p] is None and (c, p) not in fixed:
                run.status[n, c, p] = S["missing_frame"]
                run.xy[n, c, p] = np.nan

    def _resolve2d(self, n, cams, p, cands, centre, given):
        run = self.run
        for c in cams:
            cd = cands[c, p]
            if (c, p) in given:
                run.xy[n, c, p] = given[c, p]; run.status[n, c, p] = S["corrected"]
                self.kf2[c, p].seed(given[c, p], self.kf2[c, p].velocity)
            elif cd is None:
                run.status[n, c, p] = S["missing_frame"]
            elif cd.n:
                self._accept(n, c, p, cd, 0)
                self.kf2[c, p].update(cd.uv[0])
            else:
                run.xy[n, c, p] = centre[c, p]; run.status[n, c, p] = S["predicted"]
        uv = run.xy[n, cams, p].astype(float)
        if np.all(np.isfinite(uv)):
            run.xyz[n, p] = self._xyz_from(cams, list(uv), None)

    def _finish_frame(self, n):
        """Lost marking, residual and per-camera reprojection error of frame n."""
        run = self.run
        for side, cams in self.pairs.items():
            for p in self.side_paws[side]:
                if self.coast[p] > self.p.max_coast:
                    for c in cams:
                        if run.status[n, c, p] == S["predicted"]:
                            run.status[n, c, p] = S["lost"]; run.xy[n, c, p] = np.nan
                    run.xyz[n, p] = np.nan
                self._errors(n, cams, p)

    def _errors(self, n, cams, p):
        """DLT residual and per-camera reprojection error of paw p at frame n (from run.xyz and run.xy)."""
        run = self.run
        xyz = run.xyz[n, p].astype(float)
        if not np.all(np.isfinite(xyz)):
            return
        own = [c for c in cams if run.status[n, c, p] in (S["detected"], S["corrected"])]
        if own:
            e = np.linalg.norm(project(self.L[own], xyz) - run.xy[n, own, p], axis=-1)
            run.reproj[n, p, own] = e
            if len(own) >= 2:
                run.residual[n, p] = np.sqrt(np.sum(e ** 2) / (2 * len(own) - 3))
