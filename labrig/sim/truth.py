"""Ground truth of a simulated trial and the paper's tracking events found in it.

Why this module exists: calibration and tracking are scored against what the
simulator knows. :class:`GroundTruth` holds per-frame paw positions (3D and per
camera), visibility from the renderer's own occlusion (labrig.sim.scene), and
the events of the paper's Sec. 2.3 as episodes, detected from the truth alone
(:func:`find_events`, pure numpy) with the paper's thresholds.

The paw tip (issue 12, part 2: "the distal, lowest point of the paw as each
camera sees it"; labrig/track/README.md): in 3D (``xyz``) the lowest point of
the paw's surface, its sole (labrig.sim.mouse.paw_tips); in each camera
(``uv``) the bottom of the paw's rendered outline straight below the outline's
centre, with the lens distortion (labrig.sim.scene.paw_outline_tips). The two
differ: a camera above the belt sees the sole's projection inside the outline,
0.6-1.2 px above its bottom for the cameras 17 degrees up, 0.15-0.3 px for those
6 degrees up, and up to 0.25 px aside (``sole_uv`` keeps the projection). Until
session 9 ``uv`` was the sole's projection, and one tracker offset could not
fit both kinds of camera (+-0.4 px between them).

Events:

* ``collision_type_II`` - camera c's own-side front and hind paw closer than
  ``collision_px`` (default 50 px, the original tracker's threshold) in c;
* ``hidden_paw`` - an own-side paw inside c's image but covered (by the body,
  a leg, another paw...);
* ``collision_type_I`` - a visible paw of the other side within ``near_px``
  (default 30 px) of a visible own-side paw in c;
* ``fast_movement`` - a visible paw moving more than the paper's stated
  maximum inter-frame displacement (30 px in u or 15 px in v) in c.

An event is one episode: ``{frame (first), kind, camera (name), paws (names),
n_frames}``; the episode lasts while the condition holds.
"""
from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np

from labrig.conventions import PAWS

EVENT_KINDS = ("collision_type_II", "hidden_paw", "collision_type_I", "fast_movement")


@dataclasses.dataclass
class GroundTruth:
    xyz: np.ndarray           # (F, 4, 3) paw tips in 3D (the lowest point of each paw, its sole), mm
    uv: np.ndarray            # (F, C, 4, 2) the tips as each camera sees them (module docstring), pixels (0-based,
                              # upper-left; with lens distortion if on)
    visible: np.ndarray       # (F, C, 4) bool
    events: list[dict]
    camera_names: list[str]
    stance: np.ndarray | None = None       # (F, 4) bool, the gait's stance phase
    belt_speed: np.ndarray | None = None   # (F,) mm/s
    centre_uv: np.ndarray | None = None    # (F, C, 4, 2) paw ellipsoid centres in pixels (visibility is tested there)
    sole_uv: np.ndarray | None = None      # (F, C, 4, 2) the 3D tips (xyz) projected (0.2-1.3 px above uv)

    @property
    def n_frames(self) -> int:
        return self.xyz.shape[0]

    def event_counts(self) -> dict[str, int]:
        counts = {k: 0 for k in EVENT_KINDS}
        for e in self.events:
            counts[e["kind"]] = counts.get(e["kind"], 0) + 1
        return counts

    def save_npz(self, path: str | Path) -> None:
        np.savez_compressed(
            path, xyz=self.xyz, uv=self.uv, visible=self.visible,
            stance=self.stance if self.stance is not None else np.zeros((0, 4), bool),
            belt_speed=self.belt_speed if self.belt_speed is not None else np.zeros(0),
            camera_names=np.array(self.camera_names), paws=np.array(PAWS),
            events=np.array(json.dumps(self.events)))

    @classmethod
    def load_npz(cls, path: str | Path) -> "GroundTruth":
        with np.load(path, allow_pickle=False) as z:
            st, bs = z["stance"], z["belt_speed"]
            return cls(xyz=z["xyz"], uv=z["uv"], visible=z["visible"],
                       events=json.loads(str(z["events"])), camera_names=[str(c) for c in z["camera_names"]],
                       stance=st if st.size else None, belt_speed=bs if bs.size else None)

    def write_events_csv(self, path: str | Path) -> None:
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["frame", "kind", "camera", "paws", "n_frames"])
            for e in self.events:
                w.writerow([e["frame"], e["kind"], e["camera"], "+".join(e["paws"]), e["n_frames"]])

    def write_points_csv(self, path: str | Path) -> None:
        """One row per frame: per paw X,Y,Z then per camera and paw u,v,visible."""
        F, C = self.uv.shape[:2]
        head = ["frame"] + [f"{p}_{a}" for p in PAWS for a in "XYZ"]
        head += [f"{p}_{cam}_{a}" for cam in self.camera_names for p in PAWS for a in ("u", "v", "visible")]
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(head)
            for f in range(F):
                row = [f] + [f"{x:.3f}" for x in self.xyz[f].ravel()]
                for c in range(C):
                    for p in range(4):
                        row += [f"{self.uv[f, c, p, 0]:.3f}", f"{self.uv[f, c, p, 1]:.3f}", int(self.visible[f, c, p])]
                w.writerow(row)


def _runs(cond: np.ndarray):
    """(start, length) of each run of True in a 1-D bool array."""
    c = np.concatenate([[False], cond, [False]]).astype(np.int8)
    d = np.diff(c)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), (ends - starts).tolist()))


def find_events(uv: np.ndarray, visible: np.ndarray, sides: list[str], camera_names: list[str],
                width: int, height: int, collision_px: float = 50.0, near_px: float = 30.0,
                fast_u_px: float = 30.0, fast_v_px: float = 15.0) -> list[dict]:
    """The paper's events as episodes, from truth uv (F, C, 4, 2) and visible (F, C, 4)."""
    uv = np.asarray(uv, float)
    visible = np.asarray(visible, bool)
    if uv.ndim != 4 or uv.shape[2:] != (4, 2) or visible.shape != uv.shape[:3]:
        raise ValueError(f"uv must be (F, C, 4, 2) and visible (F, C, 4); got {uv.shape}, {visible.shape}")
    if len(sides) != uv.shape[1] or len(camera_names) != uv.shape[1]:
        raise ValueError("one side and one name per camera are needed")
    inside = ((uv[..., 0] >= 0) & (uv[..., 0] < width) & (uv[..., 1] >= 0) & (uv[..., 1] < height))
    events = []

    def add(kind, c, paws, cond):
        for start, n in _runs(cond):
            events.append({"frame": int(start), "kind": kind, "camera": camera_names[c],
                           "paws": [PAWS[p] for p in paws], "n_frames": int(n)})

    for c, side in enumerate(sides):
        own = [i for i, p in enumerate(PAWS) if p.endswith(side)]
        other = [i for i in range(4) if i not in own]
        front, hind = own
        d = np.linalg.norm(uv[:, c, front] - uv[:, c, hind], axis=-1)
        add("collision_type_II", c, [front, hind], inside[:, c, front] & inside[:, c, hind] & (d < collision_px))
        for p in own:
            add("hidden_paw", c, [p], inside[:, c, p] & ~visible[:, c, p])
        for p in own:
            for q in other:
                dq = np.linalg.norm(uv[:, c, p] - uv[:, c, q], axis=-1)
                add("collision_type_I", c, [p, q], visible[:, c, p] & visible[:, c, q] & (dq < near_px))
        for p in range(4):
            step = np.abs(np.diff(uv[:, c, p], axis=0))
            fast = (step[:, 0] > fast_u_px) | (step[:, 1] > fast_v_px)
            cond = np.concatenate([[False], fast & visible[1:, c, p] & visible[:-1, c, p]])
            add("fast_movement", c, [p], cond)
    events.sort(key=lambda e: (e["frame"], e["camera"], EVENT_KINDS.index(e["kind"])))
    return events
