"""Tracking accuracy against ground truth (the simulated rig): the one definition of an error.

A frame is wrong for a paw in a camera when the tracked point is more than
:data:`WRONG_PX` (15 px) from the true paw tip, or when no point was tracked;
frames where the true paw is outside the image are not scored. A run of wrong
frames that ends by itself in fewer than :data:`MAJOR_FRAMES` (25) frames is a
minor error; a run of 25 frames or more is a major error (the paper's
definition; :func:`count_error_runs` applies it to one paw track, for
``labrig demo`` here and for benchmarks/bench_track.py). Rates are given per
1000 four-camera frames, summed over the 8 camera-paw tracks (each camera
tracks the two paws of its own side), as in the paper's Table 2.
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


WRONG_PX = 15.0        # a tracked point farther than this from the truth is wrong
MAJOR_FRAMES = 25      # a wrong run this long (or longer) is a major error


def is_wrong(err_px: np.ndarray, wrong_px: float = WRONG_PX) -> np.ndarray:
    """True where an error (px) is wrong: above *wrong_px*, or NaN (nothing tracked)."""
    return ~(np.asarray(err_px, dtype=float) <= wrong_px)


def error_runs(wrong: np.ndarray, scored: np.ndarray | None = None, corrected: np.ndarray | None = None,
               *, major_frames: int = MAJOR_FRAMES, unfinished: str = "major") -> list[tuple[int, str]]:
    """(first frame, "minor" | "major") of each error of one paw track in one camera, from its
    per-frame *wrong* flags.

    Frames where *scored* is False (the true paw is outside the image) neither
    extend nor end a run. A run ended by a right frame that the user corrected
    (*corrected*) is not an error of the tracker's and is not counted. A run
    ended by itself is minor when shorter than *major_frames*, else major. A run
    still open at the last frame counts as major (*unfinished* = "major"), or
    not at all ("ignore": for a caller that counted it while tracking).
    """
    if unfinished not in ("major", "ignore"):
        raise ValueError(f"unfinished must be 'major' or 'ignore', got {unfinished!r}")
    wrong = np.asarray(wrong, bool)
    scored = np.ones_like(wrong) if scored is None else np.asarray(scored, bool)
    corrected = np.zeros_like(wrong) if corrected is None else np.asarray(corrected, bool)
    out: list[tuple[int, str]] = []
    k, start = 0, -1
    for n in np.flatnonzero(scored):
        if wrong[n]:
            if k == 0:
                start = int(n)
            k += 1
            continue
        if k and not corrected[n]:
            out.append((start, "minor" if k < major_frames else "major"))
        k = 0
    if k and unfinished == "major":
        out.append((start, "major"))
    return out


def count_error_runs(wrong: np.ndarray, scored: np.ndarray | None = None, corrected: np.ndarray | None = None,
                     *, major_frames: int = MAJOR_FRAMES, unfinished: str = "major") -> tuple[int, int]:
    """(minor, major) errors of one paw track in one camera: :func:`error_runs`, counted."""
    runs = error_runs(wrong, scored, corrected, major_frames=major_frames, unfinished=unfinished)
    return sum(kind == "minor" for _, kind in runs), sum(kind == "major" for _, kind in runs)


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
             camera_sides: list[str], wrong_px: float = WRONG_PX, major_frames: int = MAJOR_FRAMES,
             frames: slice = slice(None), image_size: tuple[int, int] | None = None) -> Accuracy:
    """Score tracked xy (F, C, P, 2) / xyz (F, P, 3) against truth uv (F, C, P, 2) / xyz (F, P, 3).

    With *image_size* (W, H), frames where the true paw is outside the image are not scored.
    """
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
        scored = None
        if image_size is not None:
            tu, tv = true_uv[:, c, p, 0], true_uv[:, c, p, 1]
            scored = (tu >= 0) & (tu < image_size[0]) & (tv >= 0) & (tv < image_size[1])
        n_minor, n_major = count_error_runs(is_wrong(e, wrong_px), scored, major_frames=major_frames)
        minor += n_minor
        major += n_major
        errs.append(e[np.isfinite(e)])
    e2 = np.concatenate(errs) if errs else np.array([np.nan])
    e3 = np.linalg.norm(xyz - true_xyz, axis=-1).ravel()
    e3 = e3[np.isfinite(e3)]
    if not len(e3):
        e3 = np.array([np.nan])
    return Accuracy(frames=int(xy.shape[0]), track_frames=int(own.sum() * xy.shape[0]), major=major, minor=minor,
                    median_px=float(np.median(e2)), p95_px=float(np.percentile(e2, 95)),
                    median_mm=float(np.median(e3)), p95_mm=float(np.percentile(e3, 95)))
