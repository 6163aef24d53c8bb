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
2. **Edge points**: from the start, rays every few degrees; on each ray the
   strongest colour change near the expected radius, located sub-pixel.
3. **Disc fit**: a robust (Tukey) geometric circle fit to the edge points,
   repeated with new rays from the new centre. The centre is the outline's,
   so shading inside the ball (light from one side) does not move it. Where
   the ball's dim side merges with a column or background of its own colour,
   the rays there take the column's edge beyond the rim, a coherent arc that
   the robust fit keeps (tuning scene 3 at 40-45 px: ~100 degrees 2-7 px out,
   the centre 2-2.5 px toward the column); so the circle of about the expected
   size through three edges that most edges lie on (labrig.calibrate.circles)
   is fitted again with the edges off it set aside, and of the fits (also one
   from the guess when the outline votes peaked away from it) the one most
   edges lie on is the ball.
4. **Judgement**: "ok" when enough rays agree all round; "occluded" when the
   agreeing rays leave a large gap (something in front of part of the ball)
   or too few agree; "none" when no outline of about the expected size is
   there. A gap whose rays have their edge farther out than the circle (a rim
   merged with what is behind it), not inside it, is no sign of occlusion.

Works on balls from ~5 to ~70 px across (the ray step and the smoothing scale
with the radius).
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from labrig.calibrate.circles import consensus_circle, fit_circle

MIN_INLIERS = 0.72          # share of rays on the outline for an "ok" ball
MAX_GAP_DEG = 75.0
MERGED_MIN = 0.6            # ... or this share of rays on it, gaps of at most MERGED_GAP_DEG, and no gap over
MERGED_GAP_DEG = 120.0      # MAX_GAP_DEG of rays whose edge is inside the circle (something in front of the ball)
SMOOTH_MAX_PX = 0.5         # the rays' image smoothing at most (ray_smoothing)
CLIMB_PX = 0.6             # how far (px) an edge is climbed to its peak at most
FIT_ROUNDS = 6              # rays re-cast from the new centre at most this often
ROUND_TOL = 0.12            # ball_size_at: a ray is on the circle within max(0.5 px, 12%)
ROUND_MIN = 0.75            # ball_size_at: share of rays on the circle (a stud seen from the side: 0.2-0.7)
OUTER_EDGE = 0.3            # ball_size_at: a ray's edge is its outermost peak of >= 0.3 of its strongest
CONSENSUS_TOL = 0.04        # find_ball: a ray's edge is on a candidate circle within max(0.5 px, 4% radius)
RADIUS_BAND = 0.15          # find_ball: candidate circles within 15% of the expected radius
TIGHT_CUT = 2.5             # find_ball: the refit from a consensus circle ignores edges 2.5 tolerances off it
WIN_MARGIN = 0.05           # find_ball: another fit replaces the first when 5% more rays (at least 3) lie on it
RESTART_AT = 0.15           # find_ball: a Hough start this share of the radius from the guess: fitted from both
SIZE_SUPPORT = 0.3          # ball_size_at: support of the chosen outline relative to the best (a ball's
                            # dim rim behind its lit cap: 0.38-0.6 of the cap's)


@dataclasses.dataclass
class Ball:
    centre: np.ndarray        # (2,) px
    radius: float             # px
    status: str               # "ok" | "occluded" | "none"
    inliers: float            # share of rays on the outline
    gap_deg: float            # largest angular gap between outline rays
    strength: float           # median edge strength on the outline (grey levels per px)
    roundness: float = 1.0    # share of rays whose edge is within max(0.5 px, ROUND_TOL) of the circle
    by_model: bool = False    # the centre is a lit-ball model's of known radius (finding._look), not the outline's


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


def _ray_edges(sm: np.ndarray, c, r: float, n_rays: int, radius_sd: float = 0.3, outer: float = 0.0):
    """Per ray: (angle, edge distance from c (NaN = none), edge strength). outer > 0: the
    outermost local peak of at least ``outer`` times the ray's strongest, not the strongest
    (a ball's dim rim on its dark side, outside the stronger edge of its lit cap)."""
    ang = np.arange(n_rays) * (2 * np.pi / n_rays)
    step = max(0.2, r / 20.0)
    s = np.arange(0.45 * r, 1.65 * r + step, step)
    dx, dy = np.cos(ang), np.sin(ang)
    mx = (c[0] + dx[:, None] * s[None]).astype(np.float32)
    my = (c[1] + dy[:, None] * s[None]).astype(np.float32)
    prof = cv2.remap(sm, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=(-1, -1, -1))
    inside = (mx >= 0) & (mx <= sm.shape[1] - 1) & (my >= 0) & (my <= sm.shape[0] - 1)
    der = np.linalg.norm(np.diff(prof, axis=1), axis=-1) / step          # (n, len(s) - 1)
    der[~(inside[:, 1:] & inside[:, :-1])] = 0.0
    mid = 0.5 * (s[1:] + s[:-1])
    prior = np.exp(-0.5 * ((mid - r) / (radius_sd * r)) ** 2)
    score = der * prior[None]
    k = np.argmax(score, axis=1)               # the prior chooses which edge ...
    if outer > 0 and score.shape[1] >= 3:
        peak = np.zeros_like(score, bool)
        peak[:, 1:-1] = (score[:, 1:-1] >= score[:, :-2]) & (score[:, 1:-1] >= score[:, 2:])
        peak &= score >= outer * score.max(axis=1, keepdims=True)
        last = score.shape[1] - 1 - np.argmax(peak[:, ::-1], axis=1)
        k = np.where(peak.any(axis=1), last, k)
    rows = np.arange(n_rays)
    # ... and the edge is the peak of the change itself, climbed to from there: where a
    # blurred edge is wider than the prior (small balls), der * prior peaks anywhere on its
    # flank and every start radius looked right (tuning scene 5: 6 px balls, blur 1.3 px)
    for _ in range(int(np.ceil(CLIMB_PX / step))):
        up = (k < len(mid) - 1) & (der[rows, np.minimum(k + 1, len(mid) - 1)] > der[rows, k])
        down = ~up & (k > 0) & (der[rows, np.maximum(k - 1, 0)] > der[rows, k])
        if not (up.any() or down.any()):
            break
        k = k + up - down
    kk = np.clip(k, 1, len(mid) - 2)
    # ... but the edge's sub-pixel place is the change itself: locating the peak of der * prior
    # pulled every edge towards the expected radius about the current centre (by about half the
    # offset when the edge is as wide as the prior), so the fit stopped short of the outline's
    # centre, on the side the start came from (the lit side: 0.2-0.35 px too high, tuning scenes)
    a, b, cc = der[rows, kk - 1], der[rows, kk], der[rows, kk + 1]
    den = a - 2 * b + cc
    off = np.where(np.abs(den) > 1e-9, 0.5 * (a - cc) / np.where(den == 0, 1, den), 0.0)
    dist = mid[kk] + np.clip(off, -1, 1) * step
    strength = der[rows, k]
    dist[(k == 0) | (k == len(mid) - 1)] = np.nan
    return ang, dist, strength


def ray_smoothing(r: float) -> float:
    """Gaussian sigma (px) of the image the rays read. Smoothing moves an outline whose inside is
    shaded (brighter towards the lit rim): the wider the blur, the farther the edge's peak moves
    off the rim (r / 10 put the lit side 0.3 px out on 15 px balls, tuning scenes 7-9)."""
    return float(np.clip(r / 25.0, 0.5, SMOOTH_MAX_PX))


@dataclasses.dataclass
class _Fit:
    c: np.ndarray             # (2,) window px
    rr: float
    ang: np.ndarray           # (n,) ray angles
    p: np.ndarray             # (n, 2) ray edges (window px; rows of ~ok are junk)
    ok: np.ndarray            # (n,) ray has an edge
    res: np.ndarray           # (n,) edge distance to the circle (inf where ~ok)
    inl: np.ndarray           # (n,) ray on the outline (the robust fit's own tolerance)
    strength: np.ndarray      # (n,)


def _fit_rounds(sm, c, rr, r, n_rays, radius_sd, outer, g, reach) -> _Fit | None:
    """Rays from c, a robust (Tukey) circle fit to their edges, rays again from its centre, until
    it stays (FIT_ROUNDS at most); None when it leaves 0.5-1.6 r or ``reach`` of g, or too few edges."""
    fit = None
    for it in range(FIT_ROUNDS):
        ang, dist, strength = _ray_edges(sm, c, rr if it == 0 else 0.5 * (rr + r), n_rays, radius_sd, outer)
        ok = np.isfinite(dist)
        if ok.sum() < 6:
            return None
        p = c + np.c_[np.cos(ang), np.sin(ang)] * np.where(ok, dist, 0.0)[:, None]
        res = np.where(ok, dist - np.nanmedian(dist), np.inf)
        w = ok.astype(float)
        cn, rn = c, rr
        for _ in range(3):                                  # Tukey IRLS
            scale = max(0.25, 1.4826 * float(np.median(np.abs(res[ok]))))
            u = res / (4.685 * scale)
            w = np.where(np.abs(u) < 1, (1 - u * u) ** 2, 0.0) * ok
            if w.sum() < 3:
                return None
            cn, rn = fit_circle(p[ok], w[ok], cn, rn)
            res = np.where(ok, np.linalg.norm(p - cn, axis=1) - rn, np.inf)
        scale = max(0.25, 1.4826 * float(np.median(np.abs(res[ok]))))
        inl = ok & (np.abs(res) < max(0.5, 2.5 * scale, 0.08 * rn))
        if not (0.5 * r < rn < 1.6 * r) or np.linalg.norm(cn - g) > reach:
            return None
        moved = float(np.linalg.norm(cn - c))
        c, rr = cn, rn
        fit = _Fit(c, float(rr), ang, p, ok, res, inl, strength)
        if moved < 0.01 and it >= 1:
            break
    return fit


def _fit_tight(sm, c, rr, r, n_rays, radius_sd, outer, g, reach) -> _Fit | None:
    """Like _fit_rounds from the circle (c, rr), but an edge farther than TIGHT_CUT consensus
    tolerances from the current circle has no weight (Tukey with that fixed cut-off): a pulled arc
    3-7 px out on a 25 px ball is inside the robust fit's own cut-off (4.7 MADs of a scatter that
    the arc itself widens) and pulls the fit back onto it."""
    cut = TIGHT_CUT * _tol(r)
    fit = None
    for _ in range(FIT_ROUNDS):
        ang, dist, strength = _ray_edges(sm, c, rr, n_rays, radius_sd, outer)
        ok = np.isfinite(dist)
        if ok.sum() < 6:
            return None
        p = c + np.c_[np.cos(ang), np.sin(ang)] * np.where(ok, dist, 0.0)[:, None]
        cn, rn = c, rr
        for _ in range(3):
            res = np.where(ok, np.linalg.norm(p - cn, axis=1) - rn, np.inf)
            u = res / cut
            w = np.where(np.abs(u) < 1, (1 - u * u) ** 2, 0.0) * ok
            if (w > 0).sum() < 6:
                return None
            cn, rn = fit_circle(p[ok], w[ok], cn, rn)
        res = np.where(ok, np.linalg.norm(p - cn, axis=1) - rn, np.inf)
        scale = max(0.25, 1.4826 * float(np.median(np.abs(res[ok]))))
        inl = ok & (np.abs(res) < max(0.5, 2.5 * scale, 0.08 * rn))
        if not (0.5 * r < rn < 1.6 * r) or np.linalg.norm(cn - g) > reach:
            return None
        moved = float(np.linalg.norm(cn - c))
        c, rr = cn, rn
        fit = _Fit(c, float(rr), ang, p, ok, res, inl, strength)
        if moved < 0.01:
            break
    return fit


def _tol(r: float) -> float:
    return max(0.5, CONSENSUS_TOL * r)


def _on_circle(fit: _Fit, r: float) -> np.ndarray:
    """(n,) bool: the fit's rays whose edge lies on its circle within the consensus tolerance."""
    return fit.ok & (np.abs(fit.res) < _tol(r))


def _consensus(fit: _Fit, r: float, g, reach: float):
    """(centre, radius) of the circle of about the expected radius r (within RADIUS_BAND) that more of
    the fit's ray edges lie on (within the consensus tolerance) than its own circle, else None."""
    return consensus_circle(fit.p, fit.ok, r, RADIUS_BAND, g, reach, _tol(r), int(_on_circle(fit, r).sum()))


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
    reach = search + 0.5 * r
    fits = [_fit_rounds(sm, c, r, r, n_rays, radius_sd, outer, g, reach)]
    if np.linalg.norm(c - g) > max(1.5, RESTART_AT * r):
        # the outline votes peaked away from the guess (a neighbour, a round stud): also fitted from the guess
        fits.append(_fit_rounds(sm, g, r, r, n_rays, radius_sd, outer, g, reach))
    for f in list(fits):
        alt = None if f is None else _consensus(f, r, g, reach)
        if alt is not None:
            # a circle of about the expected size that more ray edges lie on than on the fit's: the fit
            # took a pulled arc (the ball's dim side merging with a dark column, the outline then runs
            # along the column's edge); fitted again from there with edges off it set aside
            fits.append(_fit_tight(sm, alt[0], alt[1], r, n_rays, radius_sd, outer, g, reach))
    found = [f for f in fits if f is not None]
    if not found:
        return none
    # the first fit unless another has clearly more edges on its circle (near-ties on a partly hidden
    # ball went to a circle along the edge of what hides it: tuning scene 4 at 50 px, cam 0)
    on = [int(_on_circle(f, r).sum()) for f in found]
    k = int(np.argmax(on))
    fit = found[k] if on[k] > on[0] + max(2, WIN_MARGIN * len(found[0].ok)) else found[0]
    c, rr, ang, ok, res, inl, strength = fit.c, fit.rr, fit.ang, fit.ok, fit.res, fit.inl, fit.strength
    frac = float(inl.mean())
    tight = float((ok & (np.abs(res) < max(0.5, ROUND_TOL * rr))).mean())
    gap = _largest_gap(ang[inl])
    strength_med = float(np.median(strength[inl])) if inl.any() else 0.0
    noise = float(np.median(_edges(win, max(0.6, r / 6.0))[0]))
    if frac < 0.35 or strength_med < max(3.0, 2.0 * noise):
        return Ball(c + [x0, y0], rr, "none", frac, gap, strength_med, tight)
    status = "ok" if frac >= MIN_INLIERS and gap <= MAX_GAP_DEG else "occluded"
    if status == "occluded" and frac >= MERGED_MIN and gap <= MERGED_GAP_DEG:
        # the rays off the outline may be a rim merged with a background of its own colour (their edge
        # farther out than the circle, or none), not something in front of the ball (an edge inside it)
        scale = max(0.25, 1.4826 * float(np.median(np.abs(res[ok]))))
        beyond = ok & (res > max(0.5, 2.5 * scale, 0.08 * rr))
        if _largest_gap(ang[inl | beyond]) <= MAX_GAP_DEG:
            status = "ok"
    return Ball(c + np.array([x0, y0], float), float(rr), status, frac, gap, strength_med, tight)


def _largest_gap(a: np.ndarray) -> float:
    """The largest angular gap (degrees) between the given ray angles (360 when none)."""
    if not len(a):
        return 360.0
    a = np.sort(a)
    return float(np.degrees(np.max(np.diff(np.r_[a, a[0] + 2 * np.pi]))))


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
    candidate must be round (ROUND_MIN of the rays within ROUND_TOL of the circle), hold the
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
