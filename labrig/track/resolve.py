"""How one side's two paws are chosen and resolved at a frame (used by labrig.track.tracker.Tracker).

Why this module exists: the tracker's per-frame state machine (prediction,
windows, detection) and its per-side decision are separate concerns; this is
the decision. For each paw of the side: the pair of candidates of the two
cameras that reconstructs best (labrig.track.collisions.choose_pair: the type
III guard, the lateral gate), the two paws exclusive (both chose one blob:
the worse fit chooses again without it; a blob both take is one paw's:
labrig.track.shared_blob), then the paw's 2D points, status and
3D at the frame: a correction as given (the filters re-seeded), the chosen
pair, one camera's credible view placed on its ray at the lateral prior (the
other camera remapped), or coasting on the prediction (predicted; lost after
``max_coast``; a lost paw found again restarts its filter). Method slic2d
resolves each camera alone with its 2D filter (:meth:`SideResolver.resolve2d`).

:class:`SideResolver` is a collaborator of the Tracker: both read and write one
:class:`TrackState` (the run, the filters, the coasting counts, the lateral prior),
which is all the resolution may touch; the tracker's windows, detection and
appearance stay the tracker's.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.conventions import PAWS, paw_is_front, paw_side
from labrig.geometry.dlt import project
from labrig.store.tracks import STATUS, TrackingRun
from labrig.track import collisions as col
from labrig.track.detect import EMPTY, Candidates
from labrig.track.gaps import SEEN
from labrig.track.kalman import KalmanCV
from labrig.track.params import TrackParams
from labrig.track.priors import LateralPrior
from labrig.track.shared_blob import settle_shared_blob
from labrig.track.stance import slips, stance_line

S = STATUS
Colour = tuple[float, float, float]          # (green, hue, red) means of a paw's superpixel
Key = tuple[int, int]                        # (camera index, paw index)


@dataclasses.dataclass(frozen=True)
class PawContext:
    """The 3D predictions a paw's choice is judged against at one frame."""
    pred: np.ndarray                     # this paw's
    other_side: np.ndarray               # the other side's paw of the same girdle (type III)
    rest: tuple[np.ndarray, np.ndarray]  # its mate on this side and the diagonal paw

    @property
    def rivals(self) -> tuple[np.ndarray, ...]:
        return (self.other_side, *self.rest)


@dataclasses.dataclass
class TrackState:
    """What a tracker carries from frame to frame, shared by its steps and its side resolution."""
    run: TrackingRun
    coefs: np.ndarray                    # (C, 11) or the lens-aware coefficients
    filter3d: dict[int, KalmanCV]
    filter2d: dict[Key, KalmanCV]
    coasting: dict[int, int]             # frames a paw has been seen in neither camera
    last_colour: dict[Key, Colour]       # a paw's colour at its latest detection
    lateral: LateralPrior
    kept: np.ndarray                     # (F, C, P) bool: points the gap filling keeps (a hind paw's remapped one-camera view)
    held: dict[int, int] = dataclasses.field(default_factory=lambda: dict.fromkeys(range(4), 0))  # stance holds


class StateView:
    """Read access to a :class:`TrackState` held as ``self.state`` (the tracker and its side resolver)."""
    state: TrackState
    run = property(lambda self: self.state.run)
    coefs = property(lambda self: self.state.coefs)
    coasting = property(lambda self: self.state.coasting)
    filter3d = property(lambda self: self.state.filter3d)
    filter2d = property(lambda self: self.state.filter2d)
    last_colour = property(lambda self: self.state.last_colour)
    lateral = property(lambda self: self.state.lateral)


class SideResolver(StateView):
    """The per-side choice and resolution of labrig.track.tracker.Tracker, on the tracker's :class:`TrackState`."""

    def __init__(self, params: TrackParams, method: str, state: TrackState) -> None:
        self.params, self.method, self.state = params, method, state


    def xyz_from(self, cams: list[int], uvs: list, prior: np.ndarray | None) -> np.ndarray:
        return col.xyz_from_views(self.coefs, cams, uvs, prior)

    def lost(self, paw: int) -> bool:
        return self.coasting[paw] > self.params.max_coast

    def searching(self, paw: int) -> bool:
        """The paw is searched for more widely (recovery): coasting longer than recover_after."""
        params = self.params
        after = params.max_coast if params.recover_after is None else params.recover_after
        if params.recover_after_hind is not None and not paw_is_front(PAWS[paw]):
            after = min(after, params.recover_after_hind)
        return self.coasting[paw] > after

    def _context(self, side: str, paw: int, front: int, hind: int, pred3: dict) -> PawContext:
        other = next(q for q in range(4) if q != paw and paw_is_front(PAWS[q]) == paw_is_front(PAWS[paw])
                     and paw_side(PAWS[q]) != side)
        mate = hind if paw == front else front
        diag = next(q for q in range(4) if q not in (paw, other, mate))
        return PawContext(pred3[paw], pred3[other], (pred3[mate], pred3[diag]))

    def choose_and_resolve(self, n: int, side: str, cams: list[int], front: int, hind: int, cands: dict,
                            centre: dict, pred3: dict, colliding: dict[int, bool], given: dict) -> None:
        known = dict(pred3)
        if self.params.rivals_resolved and self.method == "full":          # the ablations stay the paper's
            # the other side's paws already resolved at this frame (seen in a camera): where they are, not
            # where their filters predicted them (a hidden paw's prediction drifts onto the far paw's blob)
            for q in range(4):
                x = self.run.xyz[n, q].astype(float)
                if q not in (front, hind) and not self.coasting[q] and np.all(np.isfinite(x)):
                    known[q] = x
        ctx = {paw: self._context(side, paw, front, hind, known) for paw in (front, hind)}
        choice = {paw: self.choose(cams, paw, cands, ctx[paw], colliding) for paw in (front, hind)}
        one_blob = self.method == "full" and self.params.shared_blob_px is not None
        if one_blob:
            cands = dict(cands)                      # this frame's candidates, less those a paw yielded
            settle_shared_blob(self, cams, front, hind, cands, ctx, colliding, choice)
        cf, ch = choice[front], choice[hind]
        if cf is not None and ch is not None and np.linalg.norm(cf.xyz - ch.xyz) < self.params.exclusive_mm:
            # both paws chose the same blob: the worse fit yields and chooses again without it; a paw that is
            # being searched for (lost) always yields to its mate that is tracked (the blob is the mate's)
            if self.searching(front) != self.searching(hind):
                loser, won = (front, ch) if self.searching(front) else (hind, cf)
            else:
                loser, won = (front, ch) if cf.cost > ch.cost else (hind, cf)
            choice[loser] = self.choose(cams, loser, cands, ctx[loser], colliding, exclude=(won.xyz,))
        margin = self.params.order_margin_mm
        if margin is not None:
            # the side's order: a hind paw is not ahead of its front paw (along world X) by more than the
            # margin, nor the front behind its hind; judged against the mate's choice when the mate is seen
            for paw, mate, sign in ((hind, front, 1.0), (front, hind, -1.0)):
                got, ref = choice[paw], choice[mate]
                if got is None or ref is None or self.coasting[mate]:
                    continue
                if sign * (got.xyz[0] - ref.xyz[0]) > margin:
                    choice[paw] = None
        for paw in (front, hind):
            self._resolve3d(n, cams, paw, cands, centre, ctx[paw], choice[paw], given)

    def _accept(self, n: int, cam: int, paw: int, cand: Candidates, k: int, status: int = S["detected"]) -> None:
        self.run.xy[n, cam, paw] = cand.uv[k]
        self.run.score[n, cam, paw] = cand.score[k]
        self.run.status[n, cam, paw] = status
        self.last_colour[cam, paw] = tuple(cand.colour[k])

    def choose(self, cams: list[int], paw: int, cands: dict, ctx: PawContext, colliding: dict[int, bool],
               exclude: tuple = ()) -> col.PairChoice | None:
        a, b = cams
        ca = cands[a, paw] if cands[a, paw] is not None else EMPTY
        cb = cands[b, paw] if cands[b, paw] is not None else EMPTY
        front = paw_is_front(PAWS[paw])
        params = self.params
        return col.choose_pair(self.coefs[[a, b]], ca.uv, cb.uv, ca.score, cb.score, pred_xyz=ctx.pred,
                               other_xyz=ctx.other_side, rivals=ctx.rivals,
                               gate_mm=params.gate_mm + params.gate_growth_mm * self.coasting[paw],
                               expected_dir=(1.0 if front and (colliding[a] or colliding[b]) else None),
                               res_tol=params.res_tol, res_max=params.res_max,
                               other_min_mm=params.type3_other_mm, pred_tol_mm=params.pred_tol_mm,
                               exclude=exclude, exclude_mm=params.exclusive_mm,
                               z_range=params.z_range, lateral=self.lateral.gate(paw),
                               lateral_other=self._other_reference(paw))

    def _other_reference(self, paw: int) -> float | None:
        """The lateral reference of the other side's paw of ``paw``'s girdle, for the pair gate (params.lateral_sides;
        None when off or unknown)."""
        if not self.params.lateral_sides or self.lateral.gate(paw) is None:
            return None
        name = PAWS[paw]
        other = next(q for q in range(4) if paw_is_front(PAWS[q]) == paw_is_front(name)
                     and paw_side(PAWS[q]) != paw_side(name))
        g = self.lateral.gate(other)
        return None if g is None else g[0]

    # -- resolving one paw of a side (3D) ------------------------------------------------------------
    def _resolve3d(self, n: int, cams: list[int], paw: int, cands: dict, centre: dict, ctx: PawContext,
                   choice: col.PairChoice | None, given: dict) -> None:
        """The paw's 2D points, status and 3D at frame n: given, a pair, one camera's view, or coasting."""
        fixed = {cam: given[cam, paw] for cam in cams if (cam, paw) in given}
        xyz: np.ndarray | None
        if fixed:
            xyz = self._take_given(n, cams, paw, cands, fixed, ctx.pred)
        else:
            xyz = self._take_pair(n, cams, paw, cands, choice) if choice is not None else \
                self._take_one_view(n, cams, paw, cands, centre, ctx)
            if xyz is not None:
                held = self._stance_hold(n, cams, paw, xyz, ctx.rest[0])
                if held is not None:
                    xyz, choice = held, None
            if xyz is not None:
                if self.searching(paw) and self.params.recover_widen > 1.0:   # found again: restart its filter
                    self.filter3d[paw].seed(xyz)
                    self.run.events.append(dict(frame=n, camera="", kind="recovered", paws=[PAWS[paw]],
                                                detail={"frames_lost": self.coasting[paw] - self.params.max_coast}))
                else:
                    self.filter3d[paw].update(xyz)
                self.coasting[paw] = 0
                if choice is not None and not choice.type3 and choice.residual <= self.params.res_tol:
                    self.lateral.follow(paw, xyz[1])
            else:
                xyz = self._coast(n, cams, paw, cands, centre, ctx)
        self.lateral.hold(paw, self.filter3d[paw])
        self.run.xyz[n, paw] = xyz
        for cam in cams:
            if cands[cam, paw] is None and (cam, paw) not in fixed:
                self.run.status[n, cam, paw] = S["missing_frame"]
                self.run.xy[n, cam, paw] = np.nan

    def _stance_hold(self, n: int, cams: list[int], paw: int, xyz: np.ndarray, mate: np.ndarray) -> np.ndarray | None:
        """Where the belt carried a paw in stance, when frame n's point slipped off that line with its mate
        near (another blob run into it: labrig.track.stance); None: the point stands. The cameras whose
        point does not project within ``stance_agree_px`` of the held position take that position (status
        predicted; gaps are filled later by labrig.track.gaps), for at most ``stance_hold_frames`` in a row."""
        params = self.params
        k = params.stance_frames
        if not params.stance_hold_frames or self.method != "full" or n < k:
            return None
        if self.state.held[paw] >= params.stance_hold_frames:
            self.state.held[paw] = 0
            return None
        seen = np.isin(self.run.status[n - k:n][:, cams, paw], SEEN).any(axis=1)
        line = stance_line(self.run.xyz[n - k:n, paw]) if seen.all() else None
        d = None if line is None else np.asarray(xyz, float) - line
        mate_near = line is not None and mate is not None and bool(np.all(np.isfinite(mate))) \
            and float(np.linalg.norm(np.asarray(mate, float) - line)) <= params.stance_mate_mm
        if line is None or d is None or not mate_near \
                or not slips(d, params.stance_slip_mm, params.stance_lift_mm, params.stance_rise_mm):
            self.state.held[paw] = 0
            return None
        self.state.held[paw] += 1
        for cam in cams:
            uv = project(self.coefs[cam], line)
            if self.run.status[n, cam, paw] == S["detected"] and \
                    float(np.hypot(*(self.run.xy[n, cam, paw] - uv))) <= params.stance_agree_px:
                continue
            self.run.xy[n, cam, paw] = uv
            self.run.status[n, cam, paw] = S["predicted"]
        self.run.events.append(dict(frame=n, camera="", kind="stance_hold", paws=[PAWS[paw]],
                                    detail={"slip_mm": [round(float(v), 2) for v in d]}))
        return line

    def _take_given(self, n: int, cams: list[int], paw: int, cands: dict, fixed: dict,
                    pred: np.ndarray) -> np.ndarray:
        """A correction: the given points as they are, the other camera's best candidate, filters re-seeded."""
        run = self.run
        for cam, xy in fixed.items():
            run.xy[n, cam, paw] = xy; run.status[n, cam, paw] = S["corrected"]
        seen = [cam for cam in cams if cam not in fixed and cands[cam, paw] is not None and cands[cam, paw].n]
        for cam in seen:
            self._accept(n, cam, paw, cands[cam, paw], 0)
        use = list(fixed) + seen
        xyz = self.xyz_from(use, [run.xy[n, cam, paw] for cam in use], pred)
        self.filter3d[paw].seed(xyz, self.filter3d[paw].velocity)
        self.coasting[paw] = 0
        return xyz

    def _take_pair(self, n: int, cams: list[int], paw: int, cands: dict, choice: col.PairChoice) -> np.ndarray:
        a, b = cams
        assert choice.i is not None and choice.j is not None       # choose_pair names a candidate of each
        self._accept(n, a, paw, cands[a, paw] if cands[a, paw] is not None else EMPTY, choice.i)
        self._accept(n, b, paw, cands[b, paw] if cands[b, paw] is not None else EMPTY, choice.j)
        if choice.type3:
            self.run.events.append(dict(frame=n, camera="", kind="collision_III", paws=[PAWS[paw]],
                                        detail={"residual": choice.residual}))
        return choice.xyz

    def _take_one_view(self, n: int, cams: list[int], paw: int, cands: dict, centre: dict,
                       ctx: PawContext) -> np.ndarray | None:
        """One camera's credible view placed on its ray at the lateral prior; the other camera remapped."""
        a, b = cams
        ca = cands[a, paw] if cands[a, paw] is not None else EMPTY
        cb = cands[b, paw] if cands[b, paw] is not None else EMPTY
        prior = self.lateral.anchored(paw, ctx.pred)
        assert prior is not None                                     # a 3D prediction has its anchored prior
        away = col.placed_elsewhere(self.coefs[[a, b]], ca.uv, cb.uv, self.params.z_range, self.params.res_tol)
        seen = []
        for cam, cd, bad in ((a, ca, away[0]), (b, cb, away[1])):
            k = next((k for k in range(cd.n) if not bad[k]), None)  # the camera's best not placed elsewhere
            if k is not None and self._credible_view(cam, paw, cd.uv[k], centre, ctx, prior):
                seen.append((float(np.hypot(*(cd.uv[k] - centre[cam, paw]))), cam, cd, k))
        if not seen:
            return None
        _, cam, cd, k = min(seen, key=lambda t: t[0])
        self._accept(n, cam, paw, cd, k)
        xyz = col.ray_point(self.coefs[cam], cd.uv[k], prior)
        other = b if cam == a else a
        if cands[other, paw] is not None:
            self.run.xy[n, other, paw] = project(self.coefs[other], xyz)
            self.run.status[n, other, paw] = S["remapped"]
            # a hind paw's one view is of the whole paw (it is not tucked under the body: post.redraw_side)
            self.state.kept[n, other, paw] = self.params.keep_remapped_hind and self.method == "full" \
                and not paw_is_front(PAWS[paw])
        return xyz

    def _credible_view(self, cam: int, paw: int, uv: np.ndarray, centre: dict, ctx: PawContext,
                       prior: np.ndarray) -> bool:
        """One camera alone is weaker evidence: near its own window centre and nearer than any other paw's
        (else it is the paw hiding this one), and its ray near the prior at a height a paw can be at."""
        params = self.params
        d_own = float(np.hypot(*(uv - centre[cam, paw])))
        d_rival = min(float(np.hypot(*(uv - project(self.coefs[cam], r)))) for r in ctx.rivals)
        if not (d_own < d_rival and d_own <= params.single_gate_px + 3.0 * self.coasting[paw]):
            return False
        rp = col.ray_point(self.coefs[cam], uv, prior)
        return bool(np.linalg.norm(rp - prior) <= params.single_gate_mm + params.gate_growth_mm * self.coasting[paw]
                    and params.z_range[0] <= rp[2] <= params.z_range[1])

    def _coast(self, n: int, cams: list[int], paw: int, cands: dict, centre: dict, ctx: PawContext) -> np.ndarray:
        """Seen in neither camera: the prediction (status predicted), the filter slowing down and held where
        a hidden paw can be (between the belt and ``max_z_mm``, along the belt within ``coast_band_mm`` of the
        other paws): a swing's velocity carried on for frames would fly the window off the animal."""
        self.coasting[paw] += 1
        kf = self.filter3d[paw]
        kf.x[3:] *= self.params.coast_damping      # a hidden paw slows down, it does not fly on
        pred = ctx.pred
        if np.all(np.isfinite(kf.x)):
            lo, hi = self.params.z_range
            band = self.params.coast_band_mm
            xs = [r[0] for r in ctx.rivals if r is not None and np.all(np.isfinite(r))]
            x_lo, x_hi = (min(xs) - band, max(xs) + band) if xs and band is not None else (-np.inf, np.inf)
            for i, (a, b) in ((0, (x_lo, x_hi)), (2, (max(lo, 0.0), hi))):    # along the belt, and height
                if not a <= kf.x[i] <= b:
                    kf.x[i] = float(np.clip(kf.x[i], a, b)); kf.x[3 + i] = 0.0
            pred = kf.x[:3].copy()
        for cam in cams:
            if cands[cam, paw] is not None:
                self.run.xy[n, cam, paw] = centre[cam, paw]
                self.run.status[n, cam, paw] = S["predicted"]
        return pred

    def resolve2d(self, n: int, cams: list[int], paw: int, cands: dict, centre: dict, given: dict) -> None:
        run = self.run
        for cam in cams:
            cd = cands[cam, paw]
            kf = self.filter2d[cam, paw]
            if (cam, paw) in given:
                run.xy[n, cam, paw] = given[cam, paw]; run.status[n, cam, paw] = S["corrected"]
                kf.seed(given[cam, paw], kf.velocity)
            elif cd is None:
                run.status[n, cam, paw] = S["missing_frame"]
            elif cd.n:
                self._accept(n, cam, paw, cd, 0)
                kf.update(cd.uv[0])
            else:
                run.xy[n, cam, paw] = centre[cam, paw]; run.status[n, cam, paw] = S["predicted"]
        uv = run.xy[n, cams, paw].astype(float)
        if np.all(np.isfinite(uv)):
            run.xyz[n, paw] = self.xyz_from(cams, list(uv), None)
