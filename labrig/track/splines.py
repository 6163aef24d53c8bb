"""Periodic paw-motion templates and the spline predictor (the paper's Eqs. 2, 7-9), done right.

A template is one stride of a paw's (u, v) in pixels, K samples over a closed
cycle, interpolated by a *periodic* cubic spline (no kink at the join).
Fitting a tracked history T(t), t = 0..N-1 frames:

* time warp: the template phase at frame t is phi + f t / K (f = stride
  frequency relative to the template's K frames per cycle), the same warp for
  fitting and for predicting, so prediction continues the fitted curve;
* the shift phi maximises the circular correlation of the midrange-centred
  history with the centred template, computed with one FFT on a phase grid
  (u's sign depends on the camera: of the two extremes, the one whose v
  amplitude is positive and whose u+v residual is smaller wins);
* amplitude a (and offset) by least squares, separately for u and for v
  (v uses u's f and phi);
* f by bounded scalar minimisation of the fit residual (continuous, not the
  original's int(50 f) steps);
* no jump at collision start: the prediction is offset so that it equals the
  last tracked point, the offset decaying with time constant ``tau`` frames.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar
from scipy.signal import butter, filtfilt

from labrig.errors import TrackingError

PHASE_GRID = 512


@dataclasses.dataclass(frozen=True)
class Template:
    """One stride of (u, v) samples (K,), pixels, centred on the midrange; closed cycle."""
    u: np.ndarray
    v: np.ndarray
    name: str = ""
    period: float = 0.0     # median frames per stride of the strides it averages (0: unknown)

    def __post_init__(self) -> None:
        u = np.asarray(self.u, float); v = np.asarray(self.v, float)
        if u.ndim != 1 or u.shape != v.shape or u.size < 8 or not np.all(np.isfinite(u)) \
                or not np.all(np.isfinite(v)):
            raise TrackingError(f"template needs finite u, v of equal length >= 8, got {u.shape}, {v.shape}")
        object.__setattr__(self, "u", u - 0.5 * (u.max() + u.min()))
        object.__setattr__(self, "v", v - 0.5 * (v.max() + v.min()))

    @property
    def K(self) -> int:
        return self.u.size

    def splines(self) -> tuple[CubicSpline, CubicSpline]:
        t = np.arange(self.K + 1) / self.K
        su = CubicSpline(t, np.append(self.u, self.u[0]), bc_type="periodic")
        sv = CubicSpline(t, np.append(self.v, self.v[0]), bc_type="periodic")
        return su, sv


@dataclasses.dataclass
class SplineFit:
    template: Template
    f: float            # cycles per K frames
    phi: float          # phase (cycles) at history frame 0
    a_u: float; c_u: float
    a_v: float; c_v: float
    t_last: int         # index of the last history frame
    off_u: float = 0.0  # continuity offset at t_last
    off_v: float = 0.0
    tau: float = 10.0
    rms_u: float = 0.0

    def predict(self, steps_ahead: ArrayLike) -> np.ndarray:
        """(n, 2) predicted (u, v) at t_last + steps_ahead (steps may be an array)."""
        s = np.atleast_1d(np.asarray(steps_ahead, float))
        su, sv = self.template.splines()
        ph = (self.phi + self.f * (self.t_last + s) / self.template.K) % 1.0
        decay = np.exp(-np.maximum(s, 0) / self.tau)
        u = self.c_u + self.a_u * su(ph) + self.off_u * decay
        v = self.c_v + self.a_v * sv(ph) + self.off_v * decay
        return np.column_stack([u, v])


def lowpass(x: np.ndarray, cutoff: float = 0.075, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass (normalised cutoff, Nyquist = 1); short input is returned as is."""
    x = np.asarray(x, float)
    b, a = butter(order, cutoff)
    if x.size <= 3 * max(len(a), len(b)):
        return x
    return filtfilt(b, a, x)


def _ls(model: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least squares y ~ a * model + c; returns a, c, rms."""
    A = np.column_stack([model, np.ones_like(model)])
    (a, c), *_ = np.linalg.lstsq(A, y, rcond=None)
    return float(a), float(c), float(np.sqrt(np.mean((A @ [a, c] - y) ** 2)))


def _shifts(tc: np.ndarray, g: np.ndarray, f: float, K: int) -> tuple[float, float]:
    """Phases maximising and minimising sum_t tc(t) g(phi + f t / K), by one FFT circular correlation.

    Both extremes are returned because the sign of the u amplitude depends on
    the camera (the animal runs left-to-right in one view, right-to-left in
    the other); v, whose sign is fixed (y down), decides between them.
    """
    M = g.size
    idx = np.round(((f * np.arange(tc.size) / K) % 1.0) * M).astype(int) % M
    h = np.bincount(idx, tc, M)
    corr = np.fft.irfft(np.fft.rfft(g) * np.conj(np.fft.rfft(h)), M)
    return int(np.argmax(corr)) / M, int(np.argmin(corr)) / M


def fit(template: Template, u_hist: ArrayLike, v_hist: ArrayLike, *, f_bounds: tuple[float, float] = (0.4, 3.0),
        tau: float = 10.0,
        smooth: bool = True) -> SplineFit:
    """Fit the template to a history of tracked (u, v) (frames oldest first, >= 8, finite)."""
    u = np.asarray(u_hist, float); v = np.asarray(v_hist, float)
    if u.shape != v.shape or u.ndim != 1 or u.size < 8:
        raise TrackingError(f"spline fit needs >= 8 history samples, got {u.shape}")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v))):
        raise TrackingError("spline fit history contains NaN")
    us = lowpass(u) if smooth else u
    tc = u - 0.5 * (us.max() + us.min())      # centred by the midrange of the smoothed history
    su, sv = template.splines()
    grid = np.arange(PHASE_GRID) / PHASE_GRID
    g = su(grid)
    t = np.arange(u.size)
    K = template.K

    def best(f: float) -> tuple | None:
        """(cost, phi, a_u, c_u, rms_u, a_v, c_v) at frequency f; v's amplitude must be positive."""
        out = None
        for phi in _shifts(tc, g, f, K):
            ph = (phi + f * t / K) % 1.0
            a_u, c_u, rms_u = _ls(su(ph), u)
            a_v, c_v, rms_v = _ls(sv(ph), v)
            c = rms_u + (rms_v if a_v > 0 else 1e3 + rms_v)
            if out is None or c < out[0]:
                out = (c, phi, a_u, c_u, rms_u, a_v, c_v)
        return out

    fs = np.linspace(f_bounds[0], f_bounds[1], 27)
    costs = [best(f)[0] for f in fs]
    i = int(np.argmin(costs))
    lo, hi = fs[max(0, i - 1)], fs[min(len(fs) - 1, i + 1)]
    f = float(minimize_scalar(lambda x: best(x)[0], bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-3}).x) if hi > lo else float(fs[i])
    _, phi, a_u, c_u, rms, a_v, c_v = best(f)      # amplitudes on the raw history: smoothing shrinks them
    sf = SplineFit(template, f, phi, a_u, c_u, a_v, c_v, t_last=u.size - 1, tau=tau, rms_u=rms)
    p = sf.predict(0)[0]
    sf.off_u, sf.off_v = float(u[-1] - p[0]), float(v[-1] - p[1])
    return sf


def fit_best(templates: Template | Sequence[Template], u_hist: ArrayLike, v_hist: ArrayLike,
             **kw: object) -> SplineFit:
    """Fit each template of a bank (or a single Template) and keep the one with the smallest u residual.

    A mouse's stride changes shape with speed, not only its period: the duty
    factor falls as it runs faster, so the swing takes a larger part of the
    cycle. One time warp cannot turn a slow stride into a fast one; a bank of
    templates from strides of different lengths can (labrig.track.templates).
    """
    bank = [templates] if isinstance(templates, Template) else list(templates)
    if not bank:
        raise TrackingError("no templates to fit")
    fits = [fit(t, u_hist, v_hist, **kw) for t in bank]
    return min(fits, key=lambda sf: sf.rms_u)
