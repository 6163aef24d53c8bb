"""Stride templates for the spline predictor: build them from tracked strides, load and save them.

The paper averaged ten strides of a mouse at constant speed into one front
and one hind template (Section 2.3.3). ``build_template`` does that for any
tracked (u, v) series of one paw in one camera: strides are cut at swing onset
(the start of the fast forward move of u),
each resampled to K samples over its cycle, centred and averaged.
The default pair shipped in labrig/track/data/default_templates.npz was
made the same way from the simulated rig's ground truth
(``labrig track template --sim --seed 20``; a seed the benchmark and the
tuning do not use), not from anyone else's data.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from importlib import resources

import numpy as np
from numpy.typing import ArrayLike

from labrig.errors import TrackingError
from labrig.track.splines import Template

DEFAULT_FILE = "default_templates.npz"


def stride_starts(u: np.ndarray, min_len: int = 10) -> np.ndarray:
    """Frame indices where a swing begins (the paw starts its fast move forward).

    Uses u only: the swing is the short, fast phase, so its direction is the
    sign of the fastest horizontal motion. (v is not used: on an oblique view
    the belt's row changes along the belt, so 'above the ground' is not a
    fixed row.)
    """
    u = np.asarray(u, float)
    du = np.gradient(np.convolve(u, np.ones(3) / 3, mode="same"))
    du[[0, -1]] = 0
    fast = np.nanpercentile(np.abs(du), 90)
    if not fast > 0:
        return np.zeros(0, int)
    sign = np.sign(np.nanmedian(du[np.abs(du) >= fast]))
    swing = sign * du > 0.3 * fast
    starts = np.flatnonzero(swing[1:] & ~swing[:-1]) + 1
    keep = []
    for s_ in starts:
        if not keep or s_ - keep[-1] >= min_len:
            keep.append(s_)
    return np.asarray(keep, int)


def _strides(u: ArrayLike, v: ArrayLike, K: int) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(length in frames, u, v resampled to K samples) of each complete, finite stride of a series."""
    u = np.asarray(u, float); v = np.asarray(v, float)
    if u.shape != v.shape or u.ndim != 1:
        raise TrackingError("template needs u and v series of the same length")
    starts = stride_starts(u)
    out = []
    tk = np.arange(K) / K
    for s0, s1 in zip(starts[:-1], starts[1:]):
        seg_u, seg_v = u[s0:s1 + 1], v[s0:s1 + 1]
        if not (np.all(np.isfinite(seg_u)) and np.all(np.isfinite(seg_v))):
            continue
        t = np.linspace(0, 1, seg_u.size)
        ru, rv = np.interp(tk, t, seg_u), np.interp(tk, t, seg_v)
        # Remove the drift of u over the stride (a closed cycle must end where it starts).
        ru = ru - (seg_u[-1] - seg_u[0]) * tk
        out.append((int(s1 - s0), ru - ru.mean(), rv - rv.max()))
    return out


def _average(strides: list, name: str) -> Template:
    lengths = np.array([s[0] for s in strides], float)
    return Template(np.mean([s[1] for s in strides], axis=0), np.mean([s[2] for s in strides], axis=0),
                    name=name, period=float(np.median(lengths)))


def build_template(u: ArrayLike, v: ArrayLike, K: int = 50, name: str = "", max_strides: int = 10) -> Template:
    """Average template of up to ``max_strides`` regular strides of one (u, v) series (pixels)."""
    strides = _strides(u, v, K)
    if len(strides) < 2:
        raise TrackingError(f"need at least 2 complete strides to build a template, found {len(strides)}")
    med = np.median([s[0] for s in strides])
    regular = [s for s in strides if 0.7 * med <= s[0] <= 1.3 * med][:max_strides]   # not a turn or stumble
    if len(regular) < 2:
        raise TrackingError("fewer than 2 regular strides: cannot build a template")
    return _average(regular, name or f"{len(regular)} strides")


def build_bank(series: Sequence[tuple[ArrayLike, ArrayLike]], K: int = 50, n_bins: int = 5, name: str = "",
               min_strides: int = 3) -> list[Template]:
    """Templates of one paw from strides of different lengths: ``n_bins`` groups by stride length.

    ``series`` is a list of (u, v) series of the same paw in cameras that film
    it from the same side (so u runs the same way). Strides are grouped into
    ``n_bins`` quantile bins of their length in frames, each averaged into a
    template (period = the bin's median length). A fast stride is not a slow
    one played faster: its swing is a larger part of the cycle, which a single
    template's time warp cannot express (see labrig.track.splines.fit_best).
    """
    strides = [s for u, v in series for s in _strides(u, v, K)]
    if len(strides) < 2:
        raise TrackingError(f"need at least 2 complete strides to build a template, found {len(strides)}")
    n_bins = max(1, min(int(n_bins), len(strides) // max(1, min_strides)))
    lengths = np.array([s[0] for s in strides], float)
    edges = np.quantile(lengths, np.linspace(0, 1, n_bins + 1))
    bank = []
    for b in range(n_bins):
        sel = [s for s in strides if edges[b] <= s[0] <= edges[b + 1]]
        if len(sel) >= 2:
            bank.append(_average(sel, f"{name} {len(sel)} strides of {np.median([s[0] for s in sel]):.0f} frames"
                                 .strip()))
    if not bank:
        raise TrackingError("fewer than 2 strides per length group: cannot build templates")
    return bank


def as_bank(t: Template | Sequence[Template]) -> list[Template]:
    """A Template or a sequence of them, as a list."""
    return [t] if isinstance(t, Template) else list(t)


def save_templates(path: str | os.PathLike, front: Template | Sequence[Template],
                   hind: Template | Sequence[Template]) -> None:
    """Write the front and hind templates (each a Template or a bank of them) to an .npz."""
    d = {}
    for kind, t in (("front", front), ("hind", hind)):
        bank = as_bank(t)
        d[f"{kind}_u"] = np.stack([x.u for x in bank]); d[f"{kind}_v"] = np.stack([x.v for x in bank])
        d[f"{kind}_name"] = np.array([x.name for x in bank]); d[f"{kind}_period"] = np.array([x.period for x in bank])
    np.savez(path, **d)


def load_templates(path: str | os.PathLike | None = None) -> dict[str, list[Template]]:
    """{'front': [Template, ...], 'hind': [...]} from a file, or the default banks shipped with labrig."""
    try:
        if path is None:
            with resources.as_file(resources.files("labrig.track") / "data" / DEFAULT_FILE) as p:
                if not os.path.exists(p):
                    raise TrackingError("the default templates are missing from labrig/track/data; "
                                        "make them with 'labrig track template --sim'")
                return _load(p)
        return _load(path)
    except (OSError, KeyError, ValueError) as exc:
        raise TrackingError(f"cannot read templates {path or DEFAULT_FILE}: {exc}") from exc


def _load(p: object) -> dict[str, list[Template]]:
    out = {}
    with np.load(p) as z:
        for kind in ("front", "hind"):
            u, v = np.atleast_2d(z[f"{kind}_u"]), np.atleast_2d(z[f"{kind}_v"])   # 1-D: a file of one template
            names = np.atleast_1d(z[f"{kind}_name"])
            periods = np.atleast_1d(z[f"{kind}_period"]) if f"{kind}_period" in z else np.zeros(len(u))
            if not (len(u) == len(v) == len(names) == len(periods)) or len(u) == 0:
                raise ValueError(f"{kind} templates: u, v, names and periods differ in number")
            out[kind] = [Template(a, b, str(n), float(T)) for a, b, n, T in zip(u, v, names, periods)]
    return out
