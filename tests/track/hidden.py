"""A paw hidden in both cameras of a simulated tuning trial, for the hidden-paw predictor tests:
the run holds the true track up to the hiding, and :meth:`HiddenSwing.predictors` gives a fresh
SplineGuide, a 3D filter and a lateral prior seeded at the last seen frame."""
from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class HiddenSwing:
    rig: object
    paw: int
    hide: int                 # the first hidden frame
    cams: list[int]
    coefs: np.ndarray
    run: object

    @property
    def truth(self):
        return self.rig.truth

    def predictors(self, params):
        from labrig.track.kalman import KalmanCV
        from labrig.track.priors import LateralPrior
        from labrig.track.spline_guide import SplineGuide
        from labrig.track.templates import load_templates
        t, paw, hide = self.truth, self.paw, self.hide
        guide = SplineGuide(params, load_templates(), self.coefs, self.rig.camera_names)
        kf = KalmanCV(3, 3.0, 1.0)
        kf.seed(t.xyz[hide - 1, paw])
        lateral = LateralPrior(10.0, 0.05, enabled=True)
        lateral.seed(paw, t.xyz[:hide, paw, 1], t.xyz[hide - 1, paw, 1])
        return guide, kf, lateral


def hidden_swing(family: str, seed: int, n_frames: int, paw: int, hide: int, *, with_3d: bool) -> HiddenSwing:
    """*paw* hidden from frame *hide* of ``SimRig(seed, n_frames, family)``; *with_3d*: the run's 3D too."""
    from labrig.geometry.lens import lens_coefs_of
    from labrig.sim.rig import SimRig
    from labrig.store.tracks import STATUS, TrackingRun
    rig = SimRig(seed=seed, n_frames=n_frames, family=family)
    side = "right" if paw in (0, 1) else "left"
    cams = [c for c in range(4) if rig.sides[c] == side]
    run = TrackingRun.empty(n_frames, 4, method="full", camera_names=rig.camera_names, labrig_version="t")
    run.xy[:hide] = rig.truth.uv[:hide]
    if with_3d:
        run.xyz[:hide] = rig.truth.xyz[:hide]
    run.status[:hide] = STATUS["detected"]
    return HiddenSwing(rig, paw, hide, cams, lens_coefs_of(rig.calibration), run)


def replay_start(family: str, seed: int, n_frames: int, params: dict | None = None, finish: bool = False):
    """``SimRig(seed, n_frames, family)`` tracked (method full) from exact frame-0 tips, with no correction, as
    benchmarks/bench_track.py starts a trial: (rig, run); ``finish``: the run as stored (its end-of-run gap
    filling and smoothing done)."""
    from labrig.conventions import PAWS
    from labrig.sim.rig import SimRig
    from labrig.track.pipeline import TrackingSession
    from labrig.track.source import as_source
    rig = SimRig(seed=seed, n_frames=n_frames, family=family)
    uv = rig.truth.uv
    rows = ["camera,paw,frame,x,y"] + [f"{c + 1},{paw},0,{uv[0, c, p, 0]:.2f},{uv[0, c, p, 1]:.2f}"
                                       for c in range(4) for p, paw in enumerate(PAWS) if paw.endswith(rig.sides[c])]
    ses = TrackingSession(as_source(rig), "\n".join(rows) + "\n", method="full", params=params)
    for _ in range(ses.next_frame, n_frames):
        ses.step({})
    return rig, ses.finish() if finish else ses.run
