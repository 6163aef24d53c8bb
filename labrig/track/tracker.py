"""The tracker's per-frame state machine (used by labrig.track.pipeline.TrackingSession).

Algorithms 1-3 of the paper per frame and side: predict with the side's 3D
Kalman filter per paw (or, for method ``slic2d``, a 2D filter per camera),
project into both cameras, detect candidates (labrig.track.detect), pick the
pair of candidates that reconstructs best (type III guard), bridge a paw one
camera cannot see from the other camera's ray (remapped), coast on the
prediction when neither sees it (predicted; lost after ``max_coast``).
Corrections (rows of later frames) replace detections at their frame and
re-seed the filters. A run can resume from a saved run at ``from_frame``. How a run
starts (the clicks' colours, the filters' seeds, a resumed run's frames) is labrig.track.start;
where each paw's windows are centred beyond its prediction is labrig.track.windows.

Method ``full`` adds three collaborators, each owning its state:
labrig.track.spline_guide.SplineGuide (type II collisions: the spline and
Algorithm 4's weights; a paw hidden in both cameras follows its template),
labrig.track.priors.LateralPrior (a world-Y reference per paw gates pairs,
anchors one-camera views and holds the 3D filter; plus the far-side paws
dropped as candidates), and the functions of labrig.track.post (short gaps
interpolated as frames arrive; at the end the 2D tracks smoothed and their 3D
recomputed).
"""
from __future__ import annotations

import logging

import time
from collections.abc import Callable

import numpy as np

from labrig import __version__
from labrig.geometry.dlt import project
from labrig.geometry.lens import lens_coefs_of
from labrig.conventions import PAWS, paw_is_front, paw_side
from labrig.errors import TrackingError
from labrig.store.tracks import STATUS, TrackingRun
from labrig.track import collisions as col
from labrig.track import post
from labrig.track import start
from labrig.track import windows as win
from labrig.track.appearance import Appearance, learn
from labrig.track.detect import Candidates, detect, reference_colour
from labrig.track.fusion import adjust_weights
from labrig.track.init import Points, check_complete
from labrig.track.kalman import KalmanCV
from labrig.track.params import TrackParams
from labrig.track.priors import LateralPrior, drop_far_paws
from labrig.track.resolve import Colour, Key, SideResolver, StateView, TrackState
from labrig.track.shade import shade_tolerant
from labrig.track.source import CallableSource, TrialSource
from labrig.track.spline_guide import SplineGuide
from labrig.track.superpixels import make_superpixels

S = STATUS
logger = logging.getLogger(__name__)


class Tracker(StateView):
    def __init__(self, src: CallableSource | TrialSource, method: str, params: TrackParams,
                 templates: dict | None) -> None:
        if src.calibration is None:
            raise TrackingError("the trial has no calibration: attach one (labrig calibrate) before tracking")
        self.src, self.method, self.params = src, method, params
        coefs = lens_coefs_of(src.calibration)           # through the calibration's lens model
        if coefs.shape[0] != len(src.camera_names):
            raise TrackingError(f"calibration has {coefs.shape[0]} cameras, the trial {len(src.camera_names)}")
        self.pairs: dict[str, list[int]] = {}
        for side in ("right", "left"):
            cams = [c for c, s in enumerate(src.camera_sides) if s == side]
            if len(cams) != 2:
                raise TrackingError(f"the {side} side needs exactly 2 cameras, the trial has {len(cams)}")
            self.pairs[side] = cams
        self.side_paws = {s: [paw for paw, name in enumerate(PAWS) if paw_side(name) == s] for s in self.pairs}
        self.superpixels = make_superpixels(params.superpixels)
        n_frames, n_cams = src.n_frames, len(src.camera_names)
        full = method == "full"
        self.state = TrackState(
            run=TrackingRun.empty(n_frames, n_cams, method=method, camera_names=src.camera_names,
                                  labrig_version=__version__),
            coefs=coefs,
            filter3d={paw: KalmanCV(3, params.kf_process_mm, params.kf_measurement_mm) for paw in range(4)},
            filter2d={(cam, paw): KalmanCV(2, params.kf2d_process_px, params.kf2d_measurement_px)
                      for s, cams in self.pairs.items() for cam in cams for paw in self.side_paws[s]},
            coasting=dict.fromkeys(range(4), 0), last_colour={}, kept=np.zeros((n_frames, n_cams, 4), bool),
            lateral=LateralPrior(params.lateral_tol_mm, params.lateral_alpha, enabled=full))
        self.sides = SideResolver(params, method, self.state)   # a side's choice and resolution at a frame
        self.ref_colour: dict[Key, Colour] = {}        # the paw's colour at init
        self.appearance: Appearance | None = None     # learned from the init clicks (params.appearance)
        self._init_samples: list = []                  # the init clicks' colour samples (appearance_update_at)
        self._shaded: tuple = (None, None)             # (appearance, its shade-tolerant form) for detection
        self._update_at: int | None = None             # the frame the appearance is learned again at
        self.forward: dict[int, float] = {}            # +1 when the animal runs towards +u in the camera
        self.guide = SplineGuide(params, templates, self.coefs, src.camera_names)
        self.templates = templates
        self.io_s = 0.0
        self._smoothed_to = 0                          # full: frames before this are smoothed (finish_run)

    # -- helpers ---------------------------------------------------------------------------------
    def crop_fn(self, cam: int, n: int) -> Callable:
        def fn(x0: int, y0: int, x1: int, y1: int) -> np.ndarray | None:
            t = time.perf_counter()
            out = self.src.crop(cam, n, x0, y0, x1, y1)
            self.io_s += time.perf_counter() - t
            return out
        return fn

    @property
    def _sides(self) -> dict[str, tuple[list[int], list[int]]]:
        return {side: (cams, self.side_paws[side]) for side, cams in self.pairs.items()}

    # -- initialisation / resume (labrig.track.start) ----------------------------------------------
    def initialise(self, init: Points, first: int) -> int:
        check_complete(init, first, self.src.camera_sides)
        params, names = self.params, self.src.camera_names
        samples = start.read_clicks(self.crop_fn, init, first, params, self.src.size, names, self.run,
                                    self.ref_colour, self.last_colour)
        start.colour_consensus(self.ref_colour, self.last_colour, params, self.run, names)
        self._init_samples = samples
        if params.appearance_update_at:
            self._update_at = first + params.appearance_update_at
        if params.appearance == "learned":
            try:
                self.appearance = learn(samples)
            except ValueError as exc:
                raise TrackingError(f"frame {first}: {exc}") from exc
        last = max(k[0] for k in init.rows)
        self._seed_filters(last)
        self.forward.update(start.forward_directions(self.coefs, self.run, self.pairs, self.side_paws, first))
        for f in range(first, last + 1):
            self._finish_frame(f)
        return last + 1

    def _seed_filters(self, n: int) -> None:
        for side, cams in self.pairs.items():
            for paw in self.side_paws[side]:
                start.seed_paw(self.state, paw, cams, n, self.src.camera_names)

    def resume(self, prior: TrackingRun, frame: int, init: Points | None, first: int) -> int:
        start.restore(self.run, prior, frame, self.src.n_frames)
        refs = prior.params.get("reference_colours")
        if refs and prior.params.get("appearance_model"):
            self.appearance = Appearance.from_dict(prior.params["appearance_model"])
        if refs and (self.params.appearance == "fixed" or self.appearance is not None):
            for key, col3 in refs.items():
                cam, paw = map(int, key.split(","))
                self.ref_colour[cam, paw] = self.last_colour[cam, paw] = tuple(col3)
            self.forward = {int(k): float(v) for k, v in prior.params.get("forward", {}).items()}
        elif init is not None:
            self.initialise(init, first)
        else:
            raise TrackingError("saved run has no reference colours; give the init file to resume")
        self._seed_filters(frame - 1)
        return frame

    # -- one frame ---------------------------------------------------------------------------------
    def step(self, n: int, given: dict[Key, tuple[float, float]]) -> None:
        three_d = self.method != "slic2d"
        pred3 = {paw: (self.filter3d[paw].predict() if three_d else None) for paw in range(4)}
        for side, cams in self.pairs.items():
            front, hind = self.side_paws[side]
            centre = {}
            for cam in cams:
                for paw in (front, hind):
                    centre[cam, paw] = (project(self.coefs[cam], pred3[paw]) if three_d
                                        else self.filter2d[cam, paw].predict())
            seen_before = not (self.coasting[front] or self.coasting[hind])
            colliding = win.guide_windows(self.guide, self.state, self.params, self.method, self.templates,
                                          n, cams, front, hind, pred3, centre)
            win.recovery_windows(self.sides, cams, (front, hind), pred3, centre)
            far = win.far_positions(self.run, n, (front, hind), pred3) if self.method == "full" else []
            far_uv = {cam: project(self.coefs[cam], np.array(far)) if far and self.params.far_split else None
                      for cam in cams}                           # each camera's far tips, for both its paws
            cands = {(cam, paw): self._detect(n, cam, paw, centre[cam, paw], colliding[cam], far_uv[cam])
                     for cam in cams for paw in (front, hind)}
            if self.method == "full" and self.params.far_paw_px is not None:
                drop_far_paws(self.coefs, cams, (front, hind), cands, centre, far, self.params.far_paw_px)
            if three_d:
                self.sides.choose_and_resolve(n, side, cams, front, hind, cands, centre, pred3, colliding, given)
            else:
                for paw in (front, hind):
                    self.sides.resolve2d(n, cams, paw, cands, centre, given)
            self._check_swap(n, cams, front, hind, seen_before)
            if self.method == "full":                                    # the ablations stay the paper's
                self.guide.follow(self.run, n, cams, front, hind)
                post.fill_gaps(self.run, self.coefs, self.params, n, cams, (front, hind), kept=self.state.kept)
        self._finish_frame(n)
        if n == self._update_at and self.appearance is not None:
            self._update_appearance(n)

    def _update_appearance(self, n: int) -> None:
        """The appearance learned again from the init clicks and the confident detections of frames
        first+1..n (issue 12 part 4: "the init clicks and the first confident frames"): own paws detected
        in both cameras of their side, each within 1.5 px of its 3D point's reprojection. The clicks'
        samples stay in, and the consensus of :func:`learn` drops a sample whose colour disagrees."""
        run, params = self.run, self.params
        first = n - params.appearance_update_at
        new: list = []
        for cams, paws in self._sides.values():
            for paw in paws:
                frames = [f for f in range(first + 1, n + 1)
                          if all(run.status[f, c, paw] == S["detected"] and run.reproj[f, paw, c] <= 1.5 for c in cams)]
                for f in frames[::max(1, len(frames) // 3)][:3]:        # up to 3 frames per paw, spread out
                    for cam in cams:
                        reference_colour(self.crop_fn(cam, f), run.xy[f, cam, paw], params=params, size=self.src.size,
                                         snap=False, cam=cam, samples=new)
        if not new:
            return
        try:
            self.appearance = learn(self._init_samples + new)
        except ValueError:
            return
        logger.info("frame %d: paw colours learned again from %d clicks and %d confident detections",
                    n, len(self._init_samples), len(new))

    def _detect(self, n: int, cam: int, paw: int, centre_uv: np.ndarray, colliding: bool,
                avoid: np.ndarray | None) -> Candidates | None:
        params = self.params
        front = paw_is_front(PAWS[paw])
        weights = params.weights_front if front else params.weights_hind
        nseg = params.n_segments(2 * params.window_x + 1, 2 * params.window_y + 1, *self.src.size)
        if self.sides.searching(paw) and params.recover_widen > 1.0:
            nseg = int(round(nseg * params.recover_widen ** 2))
        if colliding:
            if params.adjust_weights:
                weights = adjust_weights(weights, front)
            if front:
                nseg = int(round(nseg * params.collision_segments))
        return detect(self.crop_fn(cam, n), centre_uv, self.ref_colour[cam, paw], self.last_colour[cam, paw],
                      weights, params=params, superpixels=self.superpixels, size=self.src.size,
                      forward=self.forward[cam], n_segments=nseg,
                      widen=params.recover_widen if self.sides.searching(paw) and params.recover_widen > 1.0 else 1.0,
                      appearance=self._detect_appearance(), cam=cam,
                      avoid=avoid)

    def _detect_appearance(self) -> Appearance | None:
        """The appearance detection uses: the learned one, with the shade-tolerant pixel test (labrig.track.shade)."""
        if not self.params.shade_tolerant:
            return self.appearance
        if self._shaded[0] is not self.appearance:
            self._shaded = (self.appearance, shade_tolerant(self.appearance))
        return self._shaded[1]

    # -- 2D (slic2d), swaps, end of frame ------------------------------------------------------------
    def _check_swap(self, n: int, cams: list[int], front: int, hind: int, seen_before: bool) -> None:
        """Swap the side's identities when its front paw is behind its hind paw; only two paws seen at this
        frame and at the one before (``seen_before``) are compared: a coasting paw's point is its prediction,
        and a paw just found again may be on the wrong blob (no evidence of swapped identities)."""
        if self.method == "slic2d" or not seen_before or self.coasting[front] or self.coasting[hind]:
            return
        run = self.run
        fx, hx = run.xyz[n, front].astype(float), run.xyz[n, hind].astype(float)
        if col.is_swapped(fx, hx, self.params.swap_margin_mm):
            self.filter3d[front], self.filter3d[hind] = self.filter3d[hind], self.filter3d[front]
            for arr in (run.xy, run.status, run.score):
                arr[n, :, [front, hind]] = arr[n, :, [hind, front]]
            run.xyz[n, [front, hind]] = run.xyz[n, [hind, front]]
            run.events.append(dict(frame=n, camera="", kind="swap", paws=[PAWS[front], PAWS[hind]], detail={}))

    def _finish_frame(self, n: int) -> None:
        """Lost marking, residual and per-camera reprojection error of frame n."""
        run = self.run
        for cams, paws in self._sides.values():
            for paw in paws:
                if self.coasting[paw] > self.params.max_coast:
                    for cam in cams:
                        if run.status[n, cam, paw] == S["predicted"]:
                            run.status[n, cam, paw] = S["lost"]; run.xy[n, cam, paw] = np.nan
                    run.xyz[n, paw] = np.nan
                post.frame_errors(run, self.coefs, n, cams, paw)

    def finish_run(self, n: int, start: int) -> None:
        """After the last tracked frame n (method full): the last gaps, then smoothing from ``start``."""
        if self.method != "full":
            return
        start = max(start, self._smoothed_to)              # a second finish does not smooth twice
        self._smoothed_to = n + 1
        post.finish_run(self.run, self.coefs, self.params, self._sides, n, start, kept=self.state.kept)
