"""The seeds of a marker search: the ball size they agree on, and the snaps the other seeds refute.

Why this module exists: labrig.calibrate.finding starts from >= 6 clicked seeds, each snapped to the
ball at its click. Two questions are answered from the seeds alone, before any other marker is looked
for: how large the balls are (when the object file does not say), and which snaps went to a
neighbouring ball; both are here, apart from the search.
"""
from __future__ import annotations

import numpy as np

from labrig.calibrate.ball_finder import ball_sizes_at
from labrig.calibrate.marker_state import Markers
from labrig.calibrate.seedcam import pinhole_from_seeds
from labrig.errors import CalibrationError
from labrig.geometry.dlt import project
from labrig.geometry.fit import MIN_MARKERS

SIZE_AGREE = 0.12
"""Two seeds' outlines are the same size when their diameters (mm) are within 12%."""


def seed_diameter(img: np.ndarray, seeds: np.ndarray, scale: np.ndarray) -> float:
    """The ball diameter (mm) the seeds agree on, NaN when no seed shows a ball.

    Each seed offers its round outlines (labrig.calibrate.ball_finder.ball_sizes_at), in mm by the
    seeds' camera's local scale, and votes for the largest of them: a lit cap is offered inside
    its ball, never larger (the stud under a small ball is not round and seldom offered). The
    size most seeds vote for is the ball's; the median of those votes is the estimate. (Counting
    every offer instead, the caps won wherever some seeds saw only the cap: tuning scene 1735 at 12
    and 7 px, 0.57-0.64 of the diameter; 1717 and 13 at 7 px.) On a tie, the size whose outlines are
    the better supported (ball_sizes_at's support: edge strength x share of rays on it), then the
    larger: at 6 px, two seeds offered only an outline 1.45x the ball, 2 px off it (the ball with its
    stud), with a third of the support of the two seeds that voted for the ball, and the largest-wins
    tie made every ball searched for 1.3x too large (tuning scene 3 at 6 px cam 0)."""
    votes, strength = [], []
    for m in np.flatnonzero(np.all(np.isfinite(seeds), axis=1)):
        offers = [(2.0 * b.radius / scale[m], sc) for sc, b in ball_sizes_at(img, seeds[m])]
        if offers:
            d_m, sc_m = max(offers)
            votes.append(d_m)
            strength.append(sc_m)
    if not votes:
        return float("nan")
    d, w = np.array(votes), np.array(strength)
    near = np.abs(np.log(d[:, None] / d[None])) <= np.log1p(SIZE_AGREE)          # (n, n)
    support = near.sum(axis=1)
    tied = np.flatnonzero(support == support.max())
    best = max(tied, key=lambda i: (float(w[near[i]].sum()), d[i]))
    return float(np.median(d[near[best]]))


SEED_TOL_PX = 2.0
"""A snapped seed more than this far from where the other seeds' camera puts it, and farther than
its click, is a snap to a neighbour (tuning scene 5 at 6 px, cam 2: a click 3.7 px off snapped to
the ball 5.9 px away, and the camera from it predicted the rest 5-15 px wrong)."""


def check_seeds(obj, seeds, mk: Markers, image_size) -> None:
    """Worst first, a seed that snapped away from where the other seeds put it goes back to its click."""
    for _ in range(len(obj)):
        snapped = mk.with_status(("marked+snapped",))
        if mk.n_known() < MIN_MARKERS or not snapped:
            return
        worst, worst_err = -1, SEED_TOL_PX
        for m in snapped:
            others = mk.without(m)
            try:
                p = project(pinhole_from_seeds(obj, others, image_size), obj[m:m + 1])[0]
            except CalibrationError:
                continue
            e_snap, e_click = float(np.linalg.norm(mk.uv[m] - p)), float(np.linalg.norm(seeds[m] - p))
            if e_snap > worst_err and e_snap > e_click:
                worst, worst_err = m, e_snap
        if worst < 0:
            return
        mk.set_clicked(worst, seeds[worst])
