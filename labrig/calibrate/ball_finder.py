"""Finding one calibration ball near a predicted position, at a predicted size.

Why this module exists: a global blob detector (labrig.calibrate.markers.
detect_balls) needs balls that stand out from everything around them, and
its intensity centroid is pulled towards the lit side of a ball. Once a DLT
predicts where marker m must be and how large it looks, the ball can be
looked for in a small window scaled to it, by its outline alone:

1. **Locate** (Hough): every pixel with a colour edge (structure tensor over
   R, G, B, so any ball colour against any background counts, white on light
   grey included) votes for the points one radius away along its edge normal,
   both ways; the best-supported point near the prediction is the start.
2. **Edge points** (labrig.calibrate.outline_fit): from the start, rays every
   few degrees; on each ray the strongest colour change near the expected
   radius, located sub-pixel.
3. **Disc fit** (labrig.calibrate.outline_fit): a robust (Tukey) geometric
   circle fit to the edge points, repeated with new rays from the new centre.
   The centre is the outline's, so shading inside the ball (light from one
   side) does not move it. Where the ball's dim side merges with a column or
   background of its own colour, the rays there take the column's edge beyond
   the rim, a coherent arc that the robust fit keeps (tuning scene 3 at
   40-45 px: ~100 degrees 2-7 px out, the centre 2-2.5 px toward the column);
   so the circle of about the expected size through three edges that most
   edges lie on (labrig.calibrate.circles) is fitted again with the edges off
   it set aside (a held fit), and of the fits (also one from the guess when the
   outline votes peaked away from it) the one most edges lie on is the ball.
4. **Judgement** (labrig.calibrate.outline_verdict): "ok" when enough rays agree
   all round; "occluded" when the agreeing rays leave a large gap (something in
   front of part of the ball) or too few agree; "none" when no outline of about
   the expected size is there.

Works on balls from ~5 to ~70 px across (the ray step and the smoothing scale
with the radius).
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from labrig.calibrate.outline_fit import Search, consensus, fit_outline, on_circle, ray_smoothing, tol
from labrig.calibrate.outline_verdict import judge

ROUND_MIN = 0.75            # ball_size_at: share of rays on the circle (a stud seen from the side: 0.2-0.7)
OUTER_EDGE = 0.3            # ball_size_at: a ray's edge is its outermost peak of >= 0.3 of its strongest
TIGHT_CUT = 2.5             # find_ball: the refit from a consensus circle ignores edges 2.5 tolerances off it
WIN_MARGIN = 0.05           # find_ball: another fit replaces the first when 5% more rays (at least 3) lie on it
RESTART_AT = 0.15           # find_ball: a Hough start this share of the radius from the guess: fitted from both
SIZED = 0.10                # find_ball: with the radius known (radius_sd <= KNOWN_SD), a fit within 10% of it ...
KNOWN_SD = 0.15             # ... replaces a first fit off it (also fitted from the guess then) that has ...
SIZED_SUPPORT = 0.8         # ... at most 1.25x its edges on its circle (a round highlight, a lit cap, a
                            # ball's dim half against a dark stud: tuning scenes 46 and 2001-like 0.75-0.86)
SIZE_SUPPORT = 0.3          # ball_size_at: support of the chosen outline relative to the best (a ball's
                            # dim rim behind its lit cap: 0.38-0.6 of the cap's)
ALL_ROUND_INLIERS = 0.95    # Ball.all_round: share of rays on the outline ...
ALL_ROUND_GAP_DEG = 12.0    # ... and its largest gap between them (two rays missing at >= 23 px radius)


@dataclasses.dataclass
class Ball:
    centre: np.ndarray        # (2,) px
    radius: float             # px
    status: str               # "ok" | "occluded" | "none"
    inliers: float            # share of rays on the outline
    gap_deg: float            # largest angular gap between outline rays
    strength: float           # median edge strength on the outline (grey levels per px)
    roundness: float = 1.0    # share of rays whose edge is within max(0.5 px, outline_verdict.ROUND_TOL) of it
    by_model: bool = False    # the centre is a lit-ball model's (labrig.calibrate.look.look), not the outline's

    @property
    def all_round(self) -> bool:
        """The outline's rays agree all round: at least ALL_ROUND_INLIERS of them on it and no gap
        over ALL_ROUND_GAP_DEG (nothing hides or merges with any part of the rim). A ball under
        ~6 px radius (24 rays, 15 degrees apart) never is."""
        return self.status == "ok" and self.inliers >= ALL_ROUND_INLIERS and self.gap_deg <= ALL_ROUND_GAP_DEG


def as_float_rgb(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) float32 of an RGB or grey u8 image (grey replicated)."""
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    return img.astype(np.float32)


def _window(img: np.ndarray, centre, half: int):
    H, W = img.shape[:2]
    cx, cy = int(round(centre[0])), int(round(centre[1]))
    x0, x1 = max(0, cx - half), min(W, cx + half + 1)
    y0, y1 = max(0, cy - half), min(H, cy + half + 1)
    return img[y0:y1, x0:x1], x0, y0


def _edges(win: np.ndarray, sigma: float):
    """Edge magnitude and unit normal (nx, ny) from the colour structure tensor."""
    sm = cv2.GaussianBlur(win, (0, 0), sigma) if sigma > 0 else win
    gx = cv2.Sobel(sm, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(sm, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    jxx, jxy, jyy = (gx * gx).sum(-1), (gx * gy).sum(-1), (gy * gy).sum(-1)
    tr, det = jxx + jyy, jxx * jyy - jxy * jxy
    lam = 0.5 * tr + np.sqrt(np.maximum(0.25 * tr * tr - det, 0.0))
    theta = 0.5 * np.arctan2(2 * jxy, jxx - jyy)
    return np.sqrt(lam), np.cos(theta), np.sin(theta)


def _hough(win, r: float, guess_local, search: float) -> np.ndarray:
    """(2,) local point with the most outline votes within ``search`` of guess_local."""
    mag, nx, ny = _edges(win, max(0.6, r / 6.0))
    h, w = mag.shape
    thr = np.percentile(mag, 70)
    yy, xx = np.nonzero(mag > max(thr, 1e-6))
    wgt = mag[yy, xx]
    acc = np.zeros((h, w), np.float32)
    for k in (0.85, 1.0, 1.15):
        for sgn in (-1.0, 1.0):
            px = np.rint(xx + sgn * k * r * nx[yy, xx]).astype(int)
            py = np.rint(yy + sgn * k * r * ny[yy, xx]).astype(int)
            ok = (px >= 0) & (px < w) & (py >= 0) & (py < h)
            np.add.at(acc, (py[ok], px[ok]), wgt[ok])
    acc = cv2.GaussianBlur(acc, (0, 0), max(0.8, r / 5.0))
    gy_, gx_ = np.mgrid[0:h, 0:w]
    d2 = (gx_ - guess_local[0]) ** 2 + (gy_ - guess_local[1]) ** 2
    acc[d2 > search * search] = -1.0
    j, i = np.unravel_index(int(np.argmax(acc)), acc.shape)
    return np.array([i, j], float)


def find_ball(image_f: np.ndarray, guess, radius: float, search: float, radius_sd: float = 0.3,
              smooth: float | None = None, outer: float = 0.0) -> Ball:
    """The ball of about ``radius`` px whose centre lies within ``search`` px of ``guess``.

    image_f: (H, W, 3) float32 (:func:`as_float_rgb`). radius_sd: how well the radius
    is known (relative): the edge search on each ray prefers that band. smooth: the rays'
    image smoothing (px; default :func:`ray_smoothing`).
    """
    r = float(max(radius, 1.5))
    half = int(np.ceil(search + 1.9 * r + 4))
    win, x0, y0 = _window(image_f, guess, half)
    none = Ball(np.array(guess, float), r, "none", 0.0, 360.0, 0.0)
    if win.shape[0] < 5 or win.shape[1] < 5:
        return none
    g = np.array([guess[0] - x0, guess[1] - y0], float)
    c = _hough(win, r, g, max(search, 1.0))
    sm = cv2.GaussianBlur(win, (0, 0), ray_smoothing(r) if smooth is None else smooth)
    n_rays = int(np.clip(round(2 * np.pi * r / 1.5), 24, 96))
    s = Search(sm, r, n_rays, radius_sd, outer, g, search + 0.5 * r)
    known = radius_sd <= KNOWN_SD                  # the search's prediction: its size decides (SIZED)

    def sized(f) -> bool:
        return abs(f.rr / r - 1.0) <= SIZED

    fits = [fit_outline(s, c, r)]
    if np.linalg.norm(c - g) > max(1.5, RESTART_AT * r) or (known and fits[0] is not None and not sized(fits[0])):
        # the outline votes peaked away from the guess (a neighbour, a round stud): also fitted from the guess
        fits.append(fit_outline(s, g, r))
    for f in list(fits):
        alt = None if f is None else consensus(f, s)
        if alt is not None:
            # a circle of about the expected size that more ray edges lie on than on the fit's: the fit
            # took a pulled arc (the ball's dim side merging with a dark column, the outline then runs
            # along the column's edge); fitted again from there with edges off it set aside
            fits.append(fit_outline(s, alt[0], alt[1], cut=TIGHT_CUT * tol(r)))
    found = [f for f in fits if f is not None]
    if not found:
        return none
    # the first fit unless another has clearly more edges on its circle (near-ties on a partly hidden
    # ball went to a circle along the edge of what hides it: tuning scene 4 at 50 px, cam 0)
    on = [int(on_circle(f, r).sum()) for f in found]
    k = int(np.argmax(on))
    k = k if on[k] > on[0] + max(2, WIN_MARGIN * len(found[0].ok)) else 0
    if known and not sized(found[k]):
        # a circle inside the ball (a round highlight, its dim half against a dark stud, a lit cap)
        # with at most 1.25x the edges of the circle of the predicted size: the predicted size decides
        of_size = [i for i, f in enumerate(found) if sized(f) and on[i] >= SIZED_SUPPORT * on[k]]
        if of_size:
            k = max(of_size, key=lambda i: on[i])
    fit = found[k]
    noise = float(np.median(_edges(win, max(0.6, r / 6.0))[0]))
    v = judge(fit.ang, fit.ok, fit.res, fit.inl, fit.strength, fit.rr, noise)
    return Ball(fit.c + np.array([x0, y0], float), fit.rr, v.status, v.inliers, v.gap_deg, v.strength, v.roundness)


def _refined(image_f: np.ndarray, b: Ball) -> Ball:
    """An outline fitted again from itself until its radius stays (a start radius leans the
    fit towards it through the rays' prior; the edge is where the prior is centred)."""
    for _ in range(4):
        n = find_ball(image_f, b.centre, b.radius, search=max(1.5, 0.3 * b.radius), radius_sd=0.12)
        if n.status != "ok" or abs(n.radius / b.radius - 1.0) > 0.15:
            break
        done = abs(n.radius / b.radius - 1.0) < 0.02
        b = dataclasses.replace(n, roundness=b.roundness)
        if done:
            break
    return b


def ball_sizes_at(image_f: np.ndarray, click, radii=None) -> list[tuple[float, Ball]]:
    """The round, well-supported outlines about a user's click on a ball of unknown size:
    [(support, Ball)], refined, smallest first.

    Two outlines nest about a click on a ball, and the ball is the inner one in one case and
    the outer one in the other: a small ball on a Lego stud lies inside the stud's larger
    outline (the stud, seen from the side, is a flat ellipse: not round), and a ball lit from
    one side on a dark background shows a lit cap, a smaller round outline with a much
    stronger edge than the ball's dim rim on its dark side (tuning scenes 1284, 1735). So a
    candidate must be round (ROUND_MIN of the rays within outline_verdict.ROUND_TOL of the circle), hold the
    click (within max(3 px, 0.6 radius) of its centre) and have at least SIZE_SUPPORT of the
    best one's support; on each ray the edge is the outermost clear one (OUTER_EDGE), so the
    dim rim counts. Which of them is the ball is decided over all seeds (finding.seed_diameter)."""
    radii = np.geomspace(2.0, 40.0, 20) if radii is None else radii
    click = np.asarray(click, float)
    cands = []
    for r in radii:
        # the size only: a wide smoothing keeps fine structure (a lit stud ring, a column edge)
        # from making a larger outline look well supported
        b = find_ball(image_f, click, r, search=max(3.0, 0.6 * r), smooth=max(0.5, r / 10.0), outer=OUTER_EDGE)
        if (b.status != "ok" or not (0.8 * r <= b.radius <= 1.25 * r) or b.roundness < ROUND_MIN
                or np.linalg.norm(b.centre - click) > max(3.0, 0.6 * b.radius)):
            continue
        cands.append((b.strength * b.inliers, b))
    if not cands:
        return []
    top = max(sc for sc, _ in cands)
    out: list[tuple[float, Ball]] = []
    for sc, b in sorted(cands, key=lambda c: c[1].radius):
        if sc < SIZE_SUPPORT * top or (out and b.radius < 1.08 * out[-1][1].radius):
            continue                                  # weak, or the same outline from a nearby start
        out.append((sc, _refined(image_f, b)))
    return out


def ball_size_at(image_f: np.ndarray, click, radii=None) -> Ball:
    """The ball at a user's click, of unknown size, on its own: the largest of
    :func:`ball_sizes_at` (status "none" when there is none)."""
    cands = ball_sizes_at(image_f, click, radii)
    if not cands:
        return Ball(np.asarray(click, float), float("nan"), "none", 0.0, 360.0, 0.0)
    return max((b for _, b in cands), key=lambda b: b.radius)
