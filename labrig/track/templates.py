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
from importlib import resources

import numpy as np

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


def build_template(u, v, K: int = 50, name: str = "", max_strides: int = 10) -> Template:
    """Average template of up to ``max_strides`` complete strides of a (u, v) series (pixels)."""
    u = np.asarray(u, float); v = np.asarray(v, float)
    if u.shape != v.shape or u.ndim != 1:
        raise TrackingError("template needs u and v series of the same length")
    starts = stride_starts(u)
    if len(starts) < 3:
        raise TrackingError(f"need at least 2 complete strides to build a template, found {max(0, len(starts) - 1)}")
    lengths = np.diff(starts)
    med = np.median(lengths)
    us, vs = [], []
    for s0, s1 in zip(starts[:-1], starts[1:]):
        if not 0.7 * med <= s1 - s0 <= 1.3 * med:
            continue                                   # irregular stride (turn, stumble)
        seg_u, seg_v = u[s0:s1 + 1], v[s0:s1 + 1]
        if not (np.all(np.isfinite(seg_u)) and np.all(np.isfinite(seg_v))):
            continue
        t = np.linspace(0, 1, seg_u.size)
        tk = np.arange(K) / K
        ru, rv = np.interp(tk, t, seg_u), np.interp(tk, t, seg_v)
        # Remove the drift of u over the stride (a closed cycle must end where it starts).
        drift = seg_u[-1] - seg_u[0]
        ru = ru - drift * tk
        us.append(ru - ru.mean()); vs.append(rv - rv.max())
        if len(us) >= max_strides:
            break
    if len(us) < 2:
        raise TrackingError("fewer than 2 regular strides: cannot build a template")
    return Template(np.mean(us, axis=0), np.mean(vs, axis=0), name=name or f"{len(us)} strides")


def save_templates(path, front: Template, hind: Template) -> None:
    np.savez(path, front_u=front.u, front_v=front.v, hind_u=hind.u, hind_v=hind.v,
             front_name=front.name, hind_name=hind.name)


def load_templates(path=None) -> dict:
    """{'front': Template, 'hind': Template} from a file, or the default pair shipped with labrig."""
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


def _load(p) -> dict:
    with np.load(p) as z:
        return {"front": Template(z["front_u"], z["front_v"], str(z["front_name"])),
                "hind": Template(z["hind_u"], z["hind_v"], str(z["hind_name"]))}
