"""Where a blurred paw's tip error comes from (issue 12 part 2; a diagnosis, not a benchmark of run.py).

The tracker's detection is run centred on the true tip, once on the frame as rendered (with motion blur)
and once on the same frame rendered sharp (the same seed, family and instant), with the trial's learned
colour model (from a short tracked start). The candidate nearest the truth is kept in each. Printed per
camera-paw: the mean tip error (dx, dy) on the blurred and on the sharp render, and, by height in the
paw's blob (0 its bottom row, 10 its top), the mean shift of the blob's rear and front ends (blurred
minus sharp, px along travel: negative is backward). Use it on tuning families only:

    cd WORKTREE && PYTHONPATH=$PWD python benchmarks/blur_tip.py brown-blue-blur 1 300 [STEP]
"""
from __future__ import annotations

import sys

import numpy as np

import bench_track as bt
from labrig.conventions import PAWS, paw_is_front
from labrig.sim.rig import SimRig
from labrig.track import detect as dm
from labrig.track.pipeline import TrackingSession
from labrig.track.source import as_source

START = 12          # frames tracked first: the colour model learned, the detection's parameters set


def _blob_tip(tr, src, f: int, c: int, p: int, t: np.ndarray) -> tuple[np.ndarray, dict] | None:
    """(error, {row: (first, last column)}) of the candidate nearest the truth ``t``, or None."""
    P = tr.params
    seen: list = []                     # each candidate's tip pixels (detect's outlines)
    w = P.weights_front if paw_is_front(PAWS[p]) else P.weights_hind
    nseg = P.n_segments(2 * P.window_x + 1, 2 * P.window_y + 1, *src.size)
    cd = dm.detect(lambda x0, y0, x1, y1: src.crop(c, f, x0, y0, x1, y1), t, tr.ref_colour[c, p],
                   tr.ref_colour[c, p], w, params=P, superpixels=tr.superpixels, size=src.size, forward=tr.forward[c],
                   n_segments=nseg, appearance=tr._detect_appearance(), cam=c, outlines=seen)
    if cd is None or len(cd.uv) == 0 or len(seen) != len(cd.uv):
        return None
    e = cd.uv - t
    i = int(np.argmin(np.hypot(*e.T)))
    if np.hypot(*e[i]) > bt.WRONG_PX:
        return None
    xs, ys = seen[i]
    return e[i], {int(y): (int(xs[ys == y].min()), int(xs[ys == y].max())) for y in np.unique(ys)}


def main(family: str, seed: int, n_frames: int, step: int = 3) -> None:
    rig = SimRig(seed=seed, n_frames=n_frames + 1, family=family)
    src = as_source(rig)
    ses = TrackingSession(src, bt._init_csv(rig))
    for _ in range(START):
        ses.step()
    tr = ses._tr
    sharp = SimRig(seed=seed, n_frames=n_frames + 1, family=family)
    sharp.motion_blur = False
    ssrc = as_source(sharp)
    uv = rig.truth.uv
    own = [(c, p) for c in range(4) for p in range(4) if (p < 2) == (rig.sides[c] == "right")]
    err: dict = {}
    ends: dict = {}
    for f in range(START, n_frames, step):
        for c, p in own:
            t = uv[f, c, p]
            if not (0 <= t[0] < rig.width and 0 <= t[1] < rig.height):
                continue
            b, s = _blob_tip(tr, src, f, c, p, t), _blob_tip(tr, ssrc, f, c, p, t)
            if b is None or s is None:
                continue
            err.setdefault((c, p), []).append((*b[0], *s[0]))
            fwd = 1 if tr.forward[c] > 0 else -1           # rear, front: the ends against and along travel
            bot, top = max(s[1]), min(s[1])
            for y in set(b[1]) & set(s[1]):
                h = int(round(10 * (bot - y) / max(bot - top, 1)))
                (rb, fb), (rs, fs) = b[1][y][::fwd], s[1][y][::fwd]
                ends.setdefault((c, p), {}).setdefault(h, []).append((fwd * (rb - rs), fwd * (fb - fs)))
    print(f"{family} seed {seed}, frames {START}-{n_frames} every {step}: tip error blurred | sharp (px)")
    for k in sorted(err):
        a = np.array(err[k])
        print(f"  cam {k[0]} {PAWS[k[1]]:11s} n {len(a):3d}  blurred {a[:, 0].mean():+.2f}, {a[:, 1].mean():+.2f}  "
              f"sharp {a[:, 2].mean():+.2f}, {a[:, 3].mean():+.2f}")
        rows = ends.get(k, {})
        print("      rear / front end shift by height (bottom..top): " + "  ".join(
            f"{h}: {np.mean([r for r, _ in rows[h]]):+.1f}/{np.mean([q for _, q in rows[h]]):+.1f}"
            for h in sorted(rows) if 0 <= h <= 10))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), *(int(a) for a in sys.argv[4:5]))
