"""How a tracking run starts (used by labrig.track.tracker.Tracker): from the init clicks or a saved run.

From the clicks (:func:`read_clicks`): each paw's reference colour per camera, read at its click at the
first frame (the click snapped to the paw and stored as a correction), with the colour samples the
appearance is learned from; a click whose colour disagrees with the other paws' is replaced by their
median (:func:`colour_consensus`); the direction the animal runs in each camera
(:func:`forward_directions`). From a saved run (:func:`restore`): its frames before the resume frame and
its events. Either way each paw's filters are seeded from the run's positions (:func:`seed_paw`).
The tracker keeps what it owns (its appearance, the frame it is learned again at); these functions
write only what they are given.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np

from labrig.conventions import PAWS
from labrig.errors import TrackingError
from labrig.geometry.dlt import project
from labrig.store.tracks import STATUS, TrackingRun
from labrig.track import collisions as col
from labrig.track import features as ft
from labrig.track.detect import reference_colour
from labrig.track.init import Points
from labrig.track.params import TrackParams
from labrig.track.resolve import Colour, Key, TrackState

S = STATUS


def read_clicks(crop_fn: Callable, init: Points, first: int, params: TrackParams, size: tuple[int, int],
                camera_names: list[str], run: TrackingRun, ref_colour: dict[Key, Colour],
                last_colour: dict[Key, Colour]) -> list:
    """The clicks' colours at frame ``first`` into ``ref_colour`` and ``last_colour``, every click (snapped)
    into the run as corrected; returns the first frame's colour samples (for labrig.track.appearance.learn)."""
    samples: list = []
    for f in sorted({k[0] for k in init.rows}):
        for (cam, paw), xy in init.at(f).items():
            colour, xy2 = reference_colour(crop_fn(cam, f), xy, params=params, size=size,
                                           snap=params.snap, cam=cam, samples=samples if f == first else None)
            if colour is None:
                raise TrackingError(f"camera {camera_names[cam]} has no frame {f}: initialise "
                                    "on a frame every camera recorded")
            if f == first:
                ref_colour[cam, paw] = last_colour[cam, paw] = colour
            run.xy[f, cam, paw] = xy2
            run.status[f, cam, paw] = S["corrected"]
    return samples


def colour_consensus(ref_colour: dict[Key, Colour], last_colour: dict[Key, Colour], params: TrackParams,
                     run: TrackingRun, camera_names: list[str]) -> None:
    """Replace a clicked colour that disagrees with the other paws' by their median.

    The four paws of an animal share one colour; a click on a paw hidden by the
    body (or the leg) in the first frame gives the occluder's colour, and the
    tracker would then follow the occluder for ever. With 8 clicks the median is
    the paws' colour unless most of them are hidden.
    """
    if len(ref_colour) < 3:
        return
    keys = list(ref_colour)
    cols = np.array([ref_colour[k] for k in keys], float)
    ang = cols[:, 1] * (2 * np.pi / 180.0)
    med_h = (np.arctan2(np.median(np.sin(ang)), np.median(np.cos(ang))) * 180.0 / (2 * np.pi)) % 180.0
    med = (float(np.median(cols[:, 0])), float(med_h), float(np.median(cols[:, 2])))
    for key, col3 in zip(keys, cols):
        off = (ft.hue_diff(col3[1], med[1]) > 0.5 * params.hue_tol
               or abs(col3[2] - med[2]) > 0.5 * params.red_tol
               or abs(col3[0] - med[0]) > 0.5 * params.green_tol)
        if off:
            ref_colour[key] = last_colour[key] = med
            run.events.append(dict(frame=0, camera=camera_names[key[0]], kind="init_colour",
                                   paws=[PAWS[key[1]]], detail={"clicked": [float(x) for x in col3],
                                                                "used": list(med)}))


def forward_directions(coefs: np.ndarray, run: TrackingRun, pairs: dict[str, list[int]],
                       side_paws: dict[str, list[int]], first: int) -> dict[int, float]:
    """Per camera +1 when the animal runs towards +u in it (the side's front paw at ``first`` moved 10 mm in X)."""
    forward = {}
    for side, cams in pairs.items():
        for cam in cams:
            xyz = run.xyz[first, side_paws[side][0]].astype(float)
            du = project(coefs[cam], xyz + [10.0, 0, 0])[0] - project(coefs[cam], xyz)[0]
            forward[cam] = 1.0 if du >= 0 else -1.0
    return forward


def seed_paw(state: TrackState, paw: int, cams: list[int], n: int, camera_names: list[str]) -> None:
    """Seed the paw's filters from the run's positions at frames n (and n - 1 for the velocity)."""
    run = state.run
    xyz = {}
    for f in (n - 1, n):
        if f < 0:
            continue
        saved = run.xyz[f, paw].astype(float)
        uv = run.xy[f, cams, paw].astype(float)
        if np.all(np.isfinite(saved)):
            xyz[f] = saved
        elif np.all(np.isfinite(uv)):
            xyz[f] = col.xyz_from_views(state.coefs, cams, list(uv), None)
            run.xyz[f, paw] = xyz[f]
    if n not in xyz or not np.all(np.isfinite(xyz[n])):
        raise TrackingError(f"cannot seed {PAWS[paw]} at frame {n}: it needs a position in both cameras "
                            f"{', '.join(camera_names[c] for c in cams)}")
    vel = xyz[n] - xyz[n - 1] if (n - 1) in xyz and np.all(np.isfinite(xyz[n - 1])) else None
    state.filter3d[paw].seed(xyz[n], vel)
    state.lateral.seed(paw, run.xyz[max(0, n - 50):n + 1, paw, 1].astype(float), xyz[n][1])
    for cam in cams:
        a = run.xy[n, cam, paw].astype(float)
        b = run.xy[n - 1, cam, paw].astype(float) if n >= 1 else a
        state.filter2d[cam, paw].seed(a, a - b if np.all(np.isfinite(b)) else None)


def restore(run: TrackingRun, prior: TrackingRun, frame: int, n_frames: int) -> None:
    """The saved run's frames before ``frame`` and its events before it, into the (new, empty) run."""
    if not 1 <= frame < n_frames:
        raise TrackingError(f"--from-frame {frame} must be in 0..{n_frames - 1}")
    if prior.xy.shape != run.xy.shape:
        raise TrackingError(f"saved run has shape {prior.xy.shape}, this trial {run.xy.shape}")
    for name in ("xy", "status", "score", "xyz", "residual", "reproj"):
        getattr(run, name)[:frame] = getattr(prior, name)[:frame]
    run.events = [e for e in prior.events if e.get("frame", 0) < frame]
