"""Tracking accuracy against ground truth (the simulated rig), as issue 7 defines it.

A frame is wrong for a paw in a camera when the tracked point is more than
``wrong_px`` (15 px) from the true paw tip, or when no point was tracked. A
run of wrong frames that ends by itself within ``minor_frames`` (25) frames is
a minor error; a longer one is a major error. Rates are given per 1000 four-camera frames, summed over the
8 camera-paw tracks (each camera tracks the two paws of its own side), as in
benchmarks/bench_track.py and the paper's Table 2.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.conventions import PAWS, paw_side


@dataclasses.dataclass
class Accuracy:
    frames: int
    track_frames: int
    major: int
    minor: int
    median_px: float
    p95_px: float
    median_mm: float
    p95_mm: float

    @property
    def major_per_1000(self) -> float:
        return 1000.0 * self.major / max(1, self.frames)

    @property
    def minor_per_1000(self) -> float:
        return 1000.0 * self.minor / max(1, self.frames)

    def format(self) -> str:
        return (f"{self.major} major / {self.minor} minor errors in {self.frames} frames x "
                f"{self.track_frames // max(1, self.frames)} paw tracks "
                f"({self.major_per_1000:.2f} / {self.minor_per_1000:.2f} per 1000 frames; paper 2.54 / 5.29); "
                f"2D error median {self.median_px:.2f} px, p95 {self.p95_px:.2f} px; "
                f"3D error median {self.median_mm:.2f} mm, p95 {self.p95_mm:.2f} mm")


def wrong_runs(wrong: np.ndarray) -> list[tuple[int, int]]:
    """(start, length) of each run of True in a 1-D boolean array."""
    w = np.concatenate([[False], np.asarray(wrong, bool), [False]])
    d = np.diff(w.astype(np.int8))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), (ends - starts).tolist()))


def own_side_mask(camera_sides: list[str]) -> np.ndarray:
    """(C, P) True where paw p belongs to the side camera c sees."""
    return np.array([[paw_side(p) == s for p in PAWS] for s in camera_sides])


def accuracy(xy: np.ndarray, xyz: np.ndarray, true_uv: np.ndarray, true_xyz: np.ndarray,
             camera_sides: list[str], wrong_px: float = 15.0, minor_frames: int = 25,
             frames: slice = slice(None)) -> Accuracy:
    """Score tracked xy (F, C, P, 2) / xyz (F, P, 3) against truth uv (F, C, P, 2) / xyz (F, P, 3)."""
    xy, true_uv = np.asarray(xy)[frames], np.asarray(true_uv)[frames]
    xyz, true_xyz = np.asarray(xyz)[frames], np.asarray(true_xyz)[frames]
    if xy.shape != true_uv.shape:
        raise ValueError(f"tracked {xy.shape} and true {true_uv.shape} positions differ in shape")
    own = own_side_mask(camera_sides)
    err = np.linalg.norm(xy - true_uv, axis=-1)                     # (F, C, P), NaN where untracked
    major = minor = 0
    errs = []
    for c, p in zip(*np.nonzero(own)):
        e = err[:, c, p]
        wrong = ~(e <= wrong_px)                                      # NaN counts as wrong
        for start, length in wrong_runs(wrong):
            ended = start + length < len(e)
            if length <= minor_frames and ended:
                minor += 1
            else:
                major += 1
        errs.append(e[np.isfinite(e)])
    e2 = np.concatenate(errs) if errs else np.array([np.nan])
    e3 = np.linalg.norm(xyz - true_xyz, axis=-1).ravel()
    e3 = e3[np.isfinite(e3)]
    if not len(e3):
        e3 = np.array([np.nan])
    return Accuracy(frames=int(xy.shape[0]), track_frames=int(own.sum() * xy.shape[0]), major=major, minor=minor,
                    median_px=float(np.median(e2)), p95_px=float(np.percentile(e2, 95)),
                    median_mm=float(np.median(e3)), p95_mm=float(np.percentile(e3, 95)))
