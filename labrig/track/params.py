"""Tracking parameters (the paper's Section 3.2 plus labrig's additions), as one frozen dataclass.

Stored with every tracking run (``TrackingRun.params``) so a run says how it
was made. Units: pixels unless named _mm.
"""
from __future__ import annotations

import dataclasses

from labrig.errors import TrackingError
from labrig.track.fusion import WEIGHTS_F, WEIGHTS_H

METHODS = ("full", "slic3d", "slic2d")

# rig.toml [tracking] name (labrig.config.TrackingParams) -> TrackParams field
_CONFIG_NAMES = {"num_slic": "num_slic", "collision_threshold": "collision_threshold",
                 "start_frame_collision": "start_frame_collision", "paw_x_window": "window_x",
                 "paw_y_window": "window_y", "weights_front": "weights_front", "weights_hind": "weights_hind"}


@dataclasses.dataclass(frozen=True)
class TrackParams:
    window_x: int = 70                 # PawXWindowSize: sub-image half width
    window_y: int = 40                 # PawYWindowSize: sub-image half height
    median_ksize: int = 3              # the original's 1 meant no filtering
    superpixels: str = "numba"         # "numba" | "skimage"
    num_slic: int = 15000              # NumSLIC for a full frame; scaled to the sub-image
    collision_segments: float = 1.0    # x segments for front paws in a collision (original: 1.5; measured worse here)
    compactness: float = 8.0
    sigma: float = 1.0
    weights_front: tuple = WEIGHTS_F
    weights_hind: tuple = WEIGHTS_H
    adjust_weights: bool = True        # Algorithm 4 during type II collisions
    hidden_spline: bool = True         # full: a paw hidden in both cameras follows its stride template
    hidden_spline_max_rms: float = 100.0  # px: practically ungated (8 and 12 measured worse); the fit
    #                                    still needs 0.8 of a stride of history
    collision_direction: bool = True   # type II: front paw's predicted X velocity >= 0, hind's <= 0 (full)
    n_best: int = 3
    collision_threshold: float = 60.0
    collision_hysteresis: float = 50.0
    start_frame_collision: int = 20
    spline_history: int = 50
    far_paw_px: float | None = 8.0     # full: a candidate this near the other side's paw's projection is dropped
    spline_follow_px: float | None = None  # type II: a pair re-anchors the spline, one this far off drops it
    #                                    (off: 20 px gave 50 minor errors against 44 on sim seeds 0-2, 10-12)
    spline_tau: float = 12.0
    spline_max_rms: float = 6.0        # px: a worse template fit is not used (12: 59 minor errors on sim seeds
    #                                    0-2 and 10-13, 6: 49; no major error either way since the lateral reference)
    gate_mm: float = 30.0            # a pair farther than this from the 3D prediction is rejected
    gate_growth_mm: float = 3.0        # the gate widens by this per frame a paw has been coasting
    pred_tol_mm: float = 10.0          # 3D distance to the prediction, scale in the pair cost
    kf_process_mm: float = 3.0
    kf_measurement_mm: float = 1.0
    kf2d_process_px: float = 6.0
    kf2d_measurement_px: float = 2.0
    res_tol: float = 3.0               # px: DLT residual scale in the pair cost
    res_max: float = 10.0              # px: above this, the two cameras disagree
    # 'learned': the paw's colour model and thresholds come from each trial's init clicks
    # (labrig.track.appearance); 'fixed': the constants below (hue_tol ... tip_min_red, tip_radius)
    appearance: str = "learned"
    colour_norm: float | None = 3.0    # learned: Eq. 3's colour features scaled by this many of the paw's
    #                                    spreads in the fusion (None: the paper's min-max per window)
    appearance_update_at: int = 0      # learned: frames after the first at which the model is learned again from the
    #                                    init clicks plus the confident detections so far (0: from the clicks only).
    #                                    Off by default: on the tuning families (seed 1 x 200 frames) 0 / 10 / 25 gave
    #                                    2D medians 0.77/0.79/0.79, 0.82/0.69/0.79, 0.87/0.75/0.78, 0.65/0.67/0.63,
    #                                    0.99/1.00/1.08 px and minor errors 39 / 42 / 44 in all: no clear gain
    paw_share_min: float = 0.3         # learned: a candidate superpixel needs this share of paw-coloured pixels
    #                                    (pixel_max; a superpixel of pale fur whose mean is near a pale paw's has none;
    #                                    chosen on the tuning families: 0 / 0.3 / 0.5)
    shade_tolerant: bool = True        # learned: a paw pixel darker than the paw's mean is scaled to its brightness
    #                                    before the pixel_max test (labrig.track.shade: the shaded side of a paw kept)
    hue_tol: float = 30.0              # absolute hue distance to the initial paw colour
    red_tol: float = 70.0              # absolute red distance to the initial paw colour
    green_tol: float = 70.0            # absolute green distance
    paw_point: str = "tip"             # reported point: the paw 'tip' (README: the lowest point) or blob 'centre'
    tip_hue_tol: float = 12.0
    tip_radius: float = 30.0
    tip_offset_px: float = 1.4         # the tip lies this far below the lowest paw-coloured pixel centre (README)
    edge_band_px: int = 1              # learned: the tip's column weighs the paw's outline pixels within this many px
    #                                    by their paw share (features.paw_point, paw_region.edge_centre_u; 0: off)
    tip_min_red: float = 0.3           # paw pixels: the paw's hue and at least this share of its red (shading)
    single_gate_px: float = 60.0       # one-camera detection (the other is remapped) must be this close
    coast_damping: float = 0.9         # velocity factor per frame while a paw is hidden in both cameras
    coast_band_mm: float | None = 40.0  # ... and its prediction held within this of the other paws along the belt
    #                                    (and between the belt and max_z_mm); None: not held
    gate_px: float = 70.0              # a detection farther than this from the prediction is not credible
    fill_gap_frames: int = 12          # a paw predicted for at most this many frames, then seen: interpolate
    fill_remapped: bool = True         # ... also the frames remapped from the pair camera (0: no filling)
    # full: ... but a hind paw's point remapped from a one-camera view is kept (a curve's end, labrig.track.gaps):
    # a hind paw is seen whole, and its flick hidden in one camera is where the other camera's ray puts it
    # (tuning black-green-walk s1, frames 82-84: 5-12 px, the curve 19-36 px). Tuning 9 families x seeds 1-2 x
    # 200, off -> on: minor errors 29 -> 27, corrections 2 -> 2 (black-green-walk and white-green-walk s1 1 -> 0;
    # measured with the stance hold's frames also kept, not merged: docs/tracking-history.md, session 20).
    # Seeds 3-4 x 300 of white-grey-fast, black-grey-blur, brown-blue-blur, brown-green-trot: corrections 95 -> 84,
    # minor 192 -> 214, the four trials that do not cascade 26 -> 28 (session 20). For the front paws too: minor
    # 29 -> 64 on seeds 1-2 (the gallops: a front paw's one view is often of the paw partly seen under the chest)
    keep_remapped_hind: bool = True
    smooth_window: int = 5             # full: frames of the local quadratic over finished 2D tracks (0: off)
    max_coast: int = 25                # frames without any detection before a paw is 'lost'
    recover_after: int | None = None   # ... and before the recovery search starts (None: max_coast; 8 on
    #                                    white-grey-fast seed 1: corrections 4 -> 2, minor 21 -> 25: not adopted)
    # ... for a hind paw (None: recover_after). 3 fixed the demo's trial (held-out agouti-grey-walk seed 1, not a
    # benchmark seed: a hidden flick's prediction flew on and the paw coasted 25 frames; 2 major / 1 minor -> 0 / 0)
    # and left tuning 9 families x seeds 1-2 x 200 as they were, but the fast tuning trials that cascade (seeds
    # 3-4 x 300) took more corrections: white-grey-fast s4 27 -> 34, brown-blue-blur s4 14 -> 28, brown-green-trot
    # s3 10 -> 22 (session 20). Off
    recover_after_hind: int | None = None
    recover_widen: float = 2.0         # a lost paw's window (and gate) is this much wider, centred at its
    #                                    lateral reference at belt height (1: no recovery search)
    recover_ahead_mm: float | None = 30.0   # ... and, when its prediction has drifted to the wrong side of its
    #                                        seen mate, this far ahead of its hind paw (a front paw) or behind its
    #                                        front paw (a hind paw) along the belt (else, and None: at its own
    #                                        prediction, within 40 mm of the other paws)
    type3_other_mm: float = 8.0
    # World Z (up from the belt) a paw can be at: lower is a ghost, higher the nose / an ear.
    # 13 mm: above a mouse's swing (<= 10 mm) and most of a flick; the nose is at ~15 mm and
    # a flicking paw's filter carried the track up to it (sim seeds 0, 1). With the lateral
    # reference a rejected pair's one-camera path no longer runs away (a ceiling of 12 mm
    # measured worse before it). None: no limit.
    min_z_mm: float | None = None
    max_z_mm: float | None = 13.0
    single_gate_mm: float = 10.0       # one camera only: its ray must pass this close to the 3D prediction
    # full: a paw's lateral (world Y) position stays within this of its running reference
    # (the median of its two-camera positions, updated by lateral_alpha per confident frame).
    # A side camera cannot see depth: without this a one-camera view or a wrong pair lets
    # the 3D filter run away along the ray, or take the other side's paw. None: off.
    lateral_tol_mm: float | None = 10.0
    lateral_alpha: float = 0.05
    # full: a pair nearer the lateral reference of the other side's paw of the same girdle than its own is that
    # paw's, not taken (labrig.track.collisions.nearer_other_side: a gallop's front paws are 10-12 mm apart).
    # Tuning, 9 families, seeds 1, 2, 200 frames, minor errors off -> on: 48 -> 34 (brown-green-trot 9 -> 5,
    # white-grey-fast 12 -> 9, black-grey-blur 4 -> 1, brown-blue-blur 6 -> 3, brown-dark-trot 3 -> 2,
    # agouti-green-gallop 8 -> 8 (seed 1 5 -> 4, seed 2 3 -> 4), the others unchanged); corrections 2 -> 2. Off
    # since session 18: on the tuning gallops' seeds 3-6 it raised the minor errors 18 -> 35 (brown-grey-gallop s3
    # 1 -> 10, agouti-green-gallop s3 0 -> 4), and the held-out benchmark's gallop had shown it first
    # (black-dark-gallop seeds 107-110 minor 29 -> 55 with session 17's two changes; README)
    lateral_sides: bool = False
    exclusive_mm: float = 5.0          # two paws' chosen 3D points closer than this: the worse fit yields
    swap_margin_mm: float = 15.0
    order_margin_mm: float | None = 15.0   # a hind paw is never more than this ahead of its front paw (nor a front
    #                                        behind its hind; the sim's truth: at most 7 mm on the tuning families):
    #                                        a pair that would be is not taken while the mate is seen. None: off
    #                                        (holding a hidden paw's prediction behind its mate too was measured
    #                                        worse on white-grey-fast seed 1: 4 -> 15 corrections; not kept)
    snap: bool = True                  # refine a click toward the tip of its paw (labrig.track.click)
    snap_max_px: float = 3.0           # ... by at most this, inside the clicked paw's own pixels
    snap_on_tip_px: float = 1.5        # ... and not at all when the click is this near the tip already
    snap_radius: float = 5.0           # unused since the click refinement (kept: stored runs name it)
    # full: a candidate's paw pixels nearer the far side's paw's projected tip than the candidate's own superpixel
    # (and not below that tip) are dropped before its tip is found (labrig.track.detect: the near and far paw's
    # blobs merged under the body). Tuning, 200 frames, minor errors per 1000 off -> on: brown-grey-gallop seeds
    # 1, 3: 140 / 145 -> 55 / 70; white-grey-fast 1, 2: 130 / 15 -> 105 / 15; brown-green-trot 1, 2: 45 / 15 ->
    # 45 / 0; brown-dark-trot 1, 2: 10 / 5 -> 10 / 5 (corrections unchanged)
    far_split: bool = True
    # full: the smoothing leaves a point it would move by more than the first and less than the second (px) as it
    # is: a kink at lift-off or landing, not jitter or a jump (labrig.track.smooth). Tuning, seed 1, 120 frames, 2D
    # median / minor errors per 1000, off -> on: agouti-green-gallop 0.59 / 33.3 -> 0.38 / 33.3, brown-grey-gallop
    # 1.18 / 50 -> 0.97 / 50, brown-dark-trot 0.36 / 16.7 -> 0.32 / 16.7 (smoothing off: 0.41 / 41.7, 1.02 / 58.3,
    # 0.37 / 16.7; (0.7, 3.0): the same as (1.0, 4.0) within 0.01 px). None: every point smoothed
    smooth_keep_px: tuple[float, float] | None = (1.0, 4.0)
    # full: a side's choice is judged against the other side's paws where they were resolved at this frame (seen
    # in a camera), not their predictions (labrig.track.resolve; session 10)
    rivals_resolved: bool = True
    # full: a paw in stance whose point slips off the belt's line (a mate's blob run into it) is held where the
    # belt carried it, for at most this many frames in a row (labrig.track.stance; resolve.SideResolver._stance_hold;
    # session 19). Tuning 9 families x seeds 1-2 x 200 frames, off -> on: minor errors 47 -> 29, corrections 2 -> 2,
    # no trial worse; 6 fast or blurred families x seeds 3-4 x 300: minor 253 -> 206, corrections 78 -> 93 (three
    # trials that cascade: brown-blue-blur s4 4 -> 14, white-grey-fast s3 33 -> 46, s4 17 -> 12). 0: off
    stance_hold_frames: int = 8
    stance_frames: int = 4             # ... stance: this many frames seen, lateral and height within 1 mm
    stance_slip_mm: float = 2.0        # ... a point farther than this off the line (any axis) slips
    stance_lift_mm: float = 1.5        # ... unless it rose this much above it (a lift-off)
    stance_rise_mm: float = 0.3        # ... or this much while ahead of the line (a lift-off stops going back)
    stance_mate_mm: float = 20.0       # ... and only with its mate this near (a blob that can run into it)
    stance_agree_px: float = 3.0       # ... a camera whose point projects this near the held position keeps it
    # full: a paw hidden in both cameras is predicted, in each camera, where it was one stride before (plus the
    # drift) when that camera's track of it over the last hidden_stride_history frames repeats with a period
    # within this many px (labrig.track.stride), else by the stride template; None: the template only (session 10)
    hidden_stride_rms: float | None = 4.0
    hidden_stride_history: int = 120
    # full: a paw hidden in both cameras without its own repeating stride follows the paw that swings with it
    # (labrig.track.partner: at its last seen frame both swung, their velocities within this many mm per frame; a
    # trot's diagonal paw). None: off (session 10: the template)
    hidden_partner_mm: float | None = 1.0
    # full: at the end of a run each filled gap is redrawn up to the (n + 1)-th detection after it, the first n
    # detections included (labrig.track.gaps.redraw_emerging: a paw coming out from behind the body is first seen
    # partly, ahead of its tip; session 12). Tuning, 300 frames, worst paw bias / minor errors per 300 frames,
    # 0 -> 2 (the same tracking): agouti-green-gallop s1-3 0.80 / 7, 0.96 / 3, 1.59 / 27 -> 0.66 / 7, 0.94 / 2,
    # 1.32 / 21; brown-grey-gallop s1-3 1.38 / 14, 0.73 / 0, 2.27 / 16 -> 1.26 / 11, 0.68 / 0, 1.48 / 10;
    # brown-green-trot, white-grey-fast, black-green-walk, brown-dark-trot s1-2 x 200 frames: errors the same.
    # 0: off
    fill_emerging: int = 2
    # full: one blob for a side's two paws is one paw's (labrig.track.resolve): a paw's pair through its mate's best
    # candidates (within this many px) in both cameras while the mate has no pair, or two pairs through one point in
    # a camera, goes to the paw whose lateral reference is nearer the pair's world Y (a hind paw landing in front
    # of its front paw; tuning white-grey-fast seed 4). None: off
    shared_blob_px: float | None = 3.0
    # full: a paw hidden in both cameras, its history shorter than spline_history, follows its stride template only
    # where the template's step into the hidden frame is within this many px of the track's last step
    # (labrig.track.spline_guide; tuning agouti-green-gallop seed 1, the first stride: 16-19 px per frame against
    # 3-7). None: the template unchecked
    hidden_template_px: float | None = 10.0

    def __post_init__(self) -> None:
        if self.fill_emerging < 0:
            raise TrackingError(f"fill_emerging must be >= 0 detections, got {self.fill_emerging}")
        for name in ("window_x", "window_y", "num_slic", "n_best", "spline_history", "hidden_stride_history"):
            if getattr(self, name) < 1:
                raise TrackingError(f"tracking parameter {name} must be >= 1")
        if self.appearance_update_at < 0:
            raise TrackingError(f"appearance_update_at must be >= 0 frames, got {self.appearance_update_at}")
        if self.appearance not in ("learned", "fixed"):
            raise TrackingError(f"appearance must be 'learned' or 'fixed', got {self.appearance!r}")
        if self.paw_point not in ("centre", "tip"):
            raise TrackingError(f"paw_point must be 'centre' or 'tip', got {self.paw_point!r}")
        if self.smooth_window not in (0, 1) and (self.smooth_window < 3 or self.smooth_window % 2 == 0):
            raise TrackingError("smooth_window must be 0 (off) or odd and >= 3")
        if self.smooth_keep_px is not None:
            k = tuple(float(v) for v in self.smooth_keep_px)
            if len(k) != 2 or not 0 <= k[0] < k[1]:
                raise TrackingError(f"smooth_keep_px must be None or (jitter, jump) with 0 <= jitter < jump, "
                                    f"got {self.smooth_keep_px!r}")
            object.__setattr__(self, "smooth_keep_px", k)
        if self.median_ksize < 1 or self.median_ksize % 2 == 0:
            raise TrackingError("median_ksize must be odd and >= 1")
        for name in ("weights_front", "weights_hind"):
            w = tuple(float(x) for x in getattr(self, name))
            if len(w) != 8 or min(w) < 0 or sum(w) <= 0:
                raise TrackingError(f"{name} must be 8 non-negative numbers with a positive sum")
            object.__setattr__(self, name, w)

    @property
    def z_range(self) -> tuple[float, float]:
        return (-float("inf") if self.min_z_mm is None else float(self.min_z_mm),
                float("inf") if self.max_z_mm is None else float(self.max_z_mm))

    def n_segments(self, sub_w: int, sub_h: int, frame_w: int, frame_h: int) -> int:
        """The original's round(1.2 N / (frame_area / sub_area - 3)), at least 8."""
        ratio = (frame_w * frame_h) / max(1, sub_w * sub_h)
        return max(8, int(round(1.2 * self.num_slic / max(1.0, ratio - 3))))

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["weights_front"] = list(d["weights_front"]); d["weights_hind"] = list(d["weights_hind"])
        return d

    @classmethod
    def from_config(cls, tracking: object, **overrides: object) -> "TrackParams":
        """Parameters from the rig.toml ``[tracking]`` section (labrig.config.TrackingParams).

        Maps the config's names (the paper's) onto the tracker's; everything the
        config does not set keeps the tracker's default. ``overrides`` (tracker
        names) win over the config, e.g. ``superpixels="skimage"``.
        """
        if isinstance(tracking, dict):
            get = tracking.get
        else:
            def get(name: str, default: object = None) -> object:
                return getattr(tracking, name, default)
        d = {}
        for src, dst in _CONFIG_NAMES.items():
            v = get(src, None)
            if v is not None:
                d[dst] = tuple(v) if dst.startswith("weights") else v
        if not d and not isinstance(tracking, dict):
            raise TrackingError(f"not a tracking configuration: {type(tracking).__name__}")
        d.update(overrides)
        return cls.from_dict(d)

    @classmethod
    def from_dict(cls, d: dict | None) -> "TrackParams":
        d = dict(d or {})
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise TrackingError(f"unknown tracking parameters: {', '.join(sorted(unknown))}")
        for k in ("weights_front", "weights_hind"):
            if k in d:
                d[k] = tuple(d[k])
        return cls(**d)
