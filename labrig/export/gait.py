"""Gait diagram: stance and swing of each paw over time, from the 3D tracks.

A person reads a trial's locomotion at a glance from a gait diagram (the
paper's Fig. 4: one row per paw FR, HR, FL, HL, blue bars for stance, red for
swing). On a treadmill a paw is in stance when its tip rests on the belt and
is carried backwards with it, so here a frame is stance when the paw is
within ``z_tol_mm`` of its own lowest level (the belt, estimated robustly as
a low percentile of Z) AND moves backwards (dX/dt < -``min_backward_mm_s``).
Short runs (< ``min_phase_frames``) are absorbed by their neighbours.

:func:`stance_phases` and :func:`gait_summary` are pure numpy/scipy;
:func:`draw_gait_diagram` draws with OpenCV (no matplotlib dependency);
:func:`write_gait` writes the PNG.
"""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from scipy.signal import savgol_filter

from labrig.conventions import PAWS
from labrig.errors import TrackingError

STANCE, SWING, UNKNOWN = 1, 0, -1
LABELS = ("FR", "HR", "FL", "HL")
COLORS_BGR = {STANCE: (200, 90, 20), SWING: (40, 40, 215), UNKNOWN: (215, 215, 215)}


def _fill_gaps(v: np.ndarray, max_gap: int) -> np.ndarray:
    """Linearly interpolate NaN runs of at most ``max_gap`` samples that have data on both sides."""
    v = v.astype(np.float64).copy()
    ok = np.isfinite(v)
    if ok.sum() < 2:
        return v
    idx = np.arange(v.size)
    filled = np.interp(idx, idx[ok], v[ok])
    bad = ~ok
    starts = np.flatnonzero(bad & ~np.r_[False, bad[:-1]])
    ends = np.flatnonzero(bad & ~np.r_[bad[1:], False]) + 1
    for s, e in zip(starts, ends):
        if s > 0 and e < v.size and e - s <= max_gap:
            v[s:e] = filled[s:e]
    return v


def _runs(x: np.ndarray):
    """(starts, ends, values) of the runs of equal values in a 1D int array."""
    change = np.flatnonzero(np.diff(x)) + 1
    starts = np.r_[0, change]
    ends = np.r_[change, x.size]
    return starts, ends, x[starts]


def _absorb_short(phase: np.ndarray, min_len: int) -> np.ndarray:
    """Give stance/swing runs shorter than ``min_len`` (between two equal runs) the neighbours' value."""
    phase = phase.copy()
    for _ in range(3):
        starts, ends, vals = _runs(phase)
        changed = False
        for i in range(1, len(vals) - 1):
            if vals[i] != UNKNOWN and ends[i] - starts[i] < min_len and vals[i - 1] == vals[i + 1] != UNKNOWN:
                phase[starts[i]:ends[i]] = vals[i - 1]
                changed = True
        if not changed:
            break
    return phase


def stance_phases(xyz: np.ndarray, rate_hz: float, *, z_tol_mm: float = 3.0, floor_percentile: float = 5.0,
                  min_backward_mm_s: float = 20.0, smooth_frames: int = 7, max_gap: int = 5,
                  min_phase_frames: int = 3) -> np.ndarray:
    """(F, P) int8: 1 stance, 0 swing, -1 unknown (no 3D position), from (F, P, 3) xyz in mm.

    World convention (labrig.conventions): X is the running direction, so the
    belt carries stance paws towards -X; Z is up.
    """
    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.ndim != 3 or xyz.shape[2] != 3:
        raise TrackingError(f"xyz must be (frames, paws, 3), got {xyz.shape}")
    if not rate_hz > 0:
        raise TrackingError(f"rate_hz must be positive, got {rate_hz}")
    F, P, _ = xyz.shape
    out = np.full((F, P), UNKNOWN, np.int8)
    win = max(3, smooth_frames | 1)                      # odd window for Savitzky-Golay
    for p in range(P):
        X = _fill_gaps(xyz[:, p, 0], max_gap)
        Z = _fill_gaps(xyz[:, p, 2], max_gap)
        ok = np.isfinite(X) & np.isfinite(Z)
        if ok.sum() < win:
            continue
        floor = np.percentile(Z[ok], floor_percentile)
        vx = np.full(F, np.nan)
        # Derivative on each finite stretch separately (the filter needs no NaN).
        starts, ends, vals = _runs(ok.astype(np.int8))
        for s, e, v in zip(starts, ends, vals):
            if v and e - s >= win:
                vx[s:e] = savgol_filter(X[s:e], win, 2, deriv=1, delta=1.0 / rate_hz)
            elif v and e - s >= 2:
                vx[s:e] = np.gradient(X[s:e]) * rate_hz
        known = np.isfinite(vx)
        stance = known & (Z - floor < z_tol_mm) & (vx < -min_backward_mm_s)
        out[known, p] = np.where(stance[known], STANCE, SWING)
        out[:, p] = _absorb_short(out[:, p], min_phase_frames)
    return out


def gait_summary(phase: np.ndarray, rate_hz: float) -> dict[str, dict]:
    """Per paw: duty factor (stance share of known frames), strides (stance onsets), mean stride period (s)."""
    out = {}
    for p, name in enumerate(PAWS[:phase.shape[1]]):
        col = phase[:, p]
        known = col != UNKNOWN
        onsets = np.flatnonzero((col[1:] == STANCE) & (col[:-1] == SWING)) + 1
        period = float(np.mean(np.diff(onsets)) / rate_hz) if onsets.size >= 2 else float("nan")
        out[name] = {"duty_factor": float((col == STANCE).sum() / known.sum()) if known.any() else float("nan"),
                     "strides": int(onsets.size), "stride_period_s": period,
                     "known_fraction": float(known.mean()) if col.size else 0.0}
    return out


def _tick_step(duration_s: float) -> float:
    for step in (0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1, 2, 5, 10, 20, 30, 60):
        if duration_s / step <= 10:
            return step
    return 120.0


def draw_gait_diagram(phase: np.ndarray, rate_hz: float, *, width: int = 1200, row_height: int = 36,
                      title: str = "", first_frame: int = 0) -> np.ndarray:
    """(H, W, 3) uint8 BGR image of the gait diagram (rows FR, HR, FL, HL; blue stance, red swing)."""
    phase = np.asarray(phase)
    if phase.ndim != 2 or phase.shape[0] < 1:
        raise TrackingError(f"phase must be (frames >= 1, paws), got {phase.shape}")
    F, P = phase.shape
    left, right, top, gap, bottom = 70, 20, 44, 10, 56
    height = top + P * row_height + (P - 1) * gap + bottom
    if width < left + right + 10:
        raise TrackingError(f"gait diagram width {width} is too small")
    img = np.full((height, width, 3), 255, np.uint8)
    plot_w = width - left - right
    edges = left + np.round(np.arange(F + 1) * plot_w / F).astype(int)
    font = cv2.FONT_HERSHEY_SIMPLEX
    for p in range(P):
        y0 = top + p * (row_height + gap)
        starts, ends, vals = _runs(phase[:, p].astype(np.int8))
        for s, e, v in zip(starts, ends, vals):
            cv2.rectangle(img, (int(edges[s]), y0), (int(edges[e]) - 1, y0 + row_height - 1),
                          COLORS_BGR[int(v)], thickness=-1)
        label = LABELS[p] if p < len(LABELS) else f"P{p + 1}"
        cv2.putText(img, label, (12, y0 + row_height // 2 + 7), font, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    axis_y = top + P * row_height + (P - 1) * gap + 6
    cv2.line(img, (left, axis_y), (left + plot_w, axis_y), (0, 0, 0), 1)
    duration = F / rate_hz
    step = _tick_step(duration)
    t0 = first_frame / rate_hz
    for k in range(int(np.floor(duration / step)) + 1):
        t = k * step
        x = left + int(round(t / duration * plot_w))
        cv2.line(img, (x, axis_y), (x, axis_y + 6), (0, 0, 0), 1)
        cv2.putText(img, f"{t0 + t:g}", (x - 10, axis_y + 22), font, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, "time (s)", (left + plot_w // 2 - 30, axis_y + 46), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    legend = [("stance", STANCE), ("swing", SWING), ("no 3D", UNKNOWN)]
    x = width - right - 3 * 110
    for name, code in legend:
        cv2.rectangle(img, (x, 14), (x + 16, 30), COLORS_BGR[code], thickness=-1)
        cv2.putText(img, name, (x + 22, 28), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        x += 110
    if title:
        cv2.putText(img, title, (left, 28), font, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    return img


def write_gait(xyz: np.ndarray, rate_hz: float, out_path: str | Path, *, title: str = "",
               width: int = 1200, frames: slice | None = None, **phase_kw) -> tuple[Path, dict]:
    """Compute stance/swing from *xyz*, draw the diagram and write it as PNG; returns (path, summary)."""
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    phase = stance_phases(xyz, rate_hz, **phase_kw)
    first = 0
    if frames is not None:
        first = frames.indices(phase.shape[0])[0]
        phase = phase[frames]
    img = draw_gait_diagram(phase, rate_hz, width=width, title=title, first_frame=first)
    if not cv2.imwrite(str(out), img):
        raise TrackingError(f"could not write the gait diagram to {out}")
    return out, gait_summary(phase, rate_hz)
