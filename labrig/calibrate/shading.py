"""A ball's centre from a model of the whole shaded ball: the last sub-pixel step.

Why this module exists: an outline fit (labrig.calibrate.ball_finder) puts each
edge where the image changes fastest across it. On a ball lit from one side
that is not the rim: inside the rim a Lambertian sphere's brightness changes
steeply (it goes as the cosine between the surface normal and the light, and
the normal turns fastest at the limb), and once the image is blurred this
slope shifts the steepest change inwards on the lit side. The outline's
centre then sits 0.03-0.1 px off the ball's, always the same way for every
ball of a camera (they share the light), and a bias the fit cannot average
out (tuning scenes 1-9: 0.05 px along the light's direction in the image, of
opposite sign for light from in front of and from behind the ball).

Here the ball is modelled and the bias measured on the model: a disc of centre c and radius r whose
inside is ``ambient + albedo * max(0, n . l)`` (n the sphere's normal at the
pixel, l a light direction, both per colour channel's ambient and albedo),
on a local background linear in x and y, box-sampled and blurred with a
Gaussian of fitted width; the linear parts are solved exactly for each
geometry (variable projection), and c, r, the blur and l by least squares;
the background is a Fourier series in angle around the ball (a column under it). The
model, rendered without noise, is given to the same outline finder; what it finds minus
the model's centre is the finder's bias for this ball's light, blur and size, and is taken
off the found centre. The model's own centre is not used: the background around a real ball
(columns, studs) moves it more than the bias it corrects (tuning scenes 1, 4, 8), while the
bias it predicts depends on the shading and blur, which the ball's inside pins down.
labrig.calibrate.finding takes the median offset of a camera's balls off them (the bias is
mostly the camera's: its balls share the light; one ball's misfit stays out), and a ball's own
offset off a ball whose outline was found all round and whose model fits it (the background
behind a ball changes its bias: shading_bias.take_off_shading). A ball with
little shading gets none (MIN_SHADING). Tuning scenes 1, 2, 4, 6-8: centre bias 0.03-0.09 px
-> <= 0.02 px; reprojection of the true markers 0.051 -> 0.040 px median (ratio to the fit on
the true 2D positions + the same noise 1.27 -> 1.04).
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from scipy.optimize import least_squares

from labrig.calibrate.ball_finder import find_ball

BG_ORDER = 4        # the background around the ball: a Fourier series in angle of this order
MIN_SHADING = 0.25  # share of the ball's contrast the shading must have for an offset (flat balls: none)
MAX_OFFSET = 0.5    # px (per 10 px of radius above 10): a larger offset is not a shading bias


@dataclasses.dataclass
class ShadedFit:
    offset: np.ndarray      # (2,) px, the outline finder's centre minus the ball's
    radius: float
    blur: float             # px, the Gaussian's sigma
    light: np.ndarray       # (3,) unit, image frame (x right, y down, z away from the camera)
    rms: float              # grey levels, weighted
    ok: bool
    contrast: float = float("nan")   # grey levels: the model's ball (half shaded) against its background


def _light(theta: float, phi: float) -> np.ndarray:
    return np.array([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), -np.cos(theta)])


class _Model:
    """Basis images of one window at a given geometry; the residual for least_squares."""

    def __init__(self, win: np.ndarray, mask: np.ndarray, ss: int):
        self.win, self.mask, self.ss = win, mask, ss
        h, w = win.shape[:2]
        off = (np.arange(ss) + 0.5) / ss - 0.5
        self.xs = (np.arange(w)[:, None] + off[None]).ravel()
        self.ys = (np.arange(h)[:, None] + off[None]).ravel()
        self.y = win[mask]                                   # (n, 3)
        self.weights = np.ones(len(self.y))
        gy, gx = np.mgrid[0:h, 0:w]
        self.gx, self.gy = gx[mask].astype(float), gy[mask].astype(float)

    def basis(self, q) -> np.ndarray:
        cx, cy, r, ls, th, ph = q
        h, w = self.win.shape[:2]
        dx = (self.xs - cx)[None, :] / r
        dy = (self.ys - cy)[:, None] / r
        rho2 = dx * dx + dy * dy
        inside = rho2 < 1.0
        lx, ly, lz = _light(th, ph)
        nz = -np.sqrt(np.maximum(1.0 - rho2, 0.0))
        shade = np.maximum(dx * lx + dy * ly + nz * lz, 0.0) * inside
        cov = inside.astype(np.float32)
        sub = np.stack([cov, shade.astype(np.float32)], -1)
        # the box sampling: each pixel the mean of its ss x ss subpixels (INTER_AREA at an integer factor;
        # the same as reshape(h, ss, w, ss, 2).mean(axis=(1, 3)) to 1e-7, 15-40x faster)
        px = cv2.resize(sub, (w, h), interpolation=cv2.INTER_AREA)
        sigma = float(np.exp(ls))
        px = cv2.GaussianBlur(px, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE) if sigma > 0.05 else px
        cov_p, shade_p = px[..., 0][self.mask], px[..., 1][self.mask]
        out = 1.0 - cov_p
        ang = np.arctan2(self.gy - cy, self.gx - cx)
        cols = [cov_p, shade_p, out, out * (np.hypot(self.gx - cx, self.gy - cy) - r)]
        for k in range(1, BG_ORDER + 1):
            cols += [out * np.cos(k * ang), out * np.sin(k * ang)]
        return np.stack(cols, -1)

    def _solve(self, q):
        A = self.basis(q) * np.sqrt(self.weights)[:, None]
        Y = self.y * np.sqrt(self.weights)[:, None]
        N = A.T @ A
        N += np.eye(len(N)) * (1e-9 * np.trace(N) + 1e-12)        # a column may vanish (no shade)
        return A, Y, np.linalg.solve(N, A.T @ Y)

    def coef(self, q) -> np.ndarray:
        return self._solve(q)[2]

    def residual(self, q) -> np.ndarray:
        A, Y, coef = self._solve(q)
        return (A @ coef - Y).ravel()

    def render(self, q, coef) -> np.ndarray:
        """The model's whole window (h, w, 3) float32 (no noise)."""
        full = _Model(self.win, np.ones(self.win.shape[:2], bool), self.ss)
        img = (full.basis(q) @ coef).reshape(self.win.shape)
        return img.astype(np.float32)


def _window_model(image_f: np.ndarray, c0: np.ndarray, reach: float, r0: float, blur0: float):
    """(model, centre in the window, x0, y0) of the window about ``c0`` that holds a disc of
    ``reach`` px plus its blurred ring, or None when it leaves the image or the ball is < 1.5 px."""
    ring = max(2.0, 2.5 * blur0 + 1.0)
    half = int(np.ceil(reach + ring + 3.0 * blur0 + 3))
    H, W = image_f.shape[:2]
    ix, iy = int(round(c0[0])), int(round(c0[1]))
    x0, y0 = ix - half, iy - half
    if x0 < 0 or y0 < 0 or ix + half + 1 > W or iy + half + 1 > H or r0 < 1.5:
        return None
    win = image_f[y0:iy + half + 1, x0:ix + half + 1]
    gy, gx = np.mgrid[0:win.shape[0], 0:win.shape[1]]
    lc = c0 - [x0, y0]
    mask = np.hypot(gx - lc[0], gy - lc[1]) <= reach + ring
    ss = 4 if r0 < 8 else (3 if r0 < 16 else 2)
    return _Model(win, mask, ss), lc, x0, y0


def shading_offset(image_f: np.ndarray, centre, radius: float, blur0: float = 0.8,
                   rounds: int = 1, max_nfev: int = 8) -> ShadedFit:
    """How far the outline finder's centre sits off the ball's for the ball at an outline fit
    (centre, radius): the model is fitted to the image, rendered without noise, and found again.

    image_f: (H, W, 3) float32. Returns the fit with ``offset`` (found - model centre, px) and
    ``ok`` False (offset zero) when the window leaves the image or the model's outline is not
    found again near its centre."""
    c0 = np.asarray(centre, float)
    r0 = float(radius)
    fail = ShadedFit(np.zeros(2), r0, blur0, np.array([0.0, 0.0, -1.0]), float("nan"), False)
    got = _window_model(image_f, c0, r0, r0, blur0)
    if got is None:
        return fail
    mod, lc, x0, y0 = got
    ls0 = float(np.log(max(blur0, 0.3)))
    starts = [np.array([lc[0], lc[1], r0, ls0, th, ph]) for th in (0.0, 0.8, 1.6)
              for ph in (np.arange(6) * np.pi / 3 if th > 0 else (0.0,))]
    q = min(starts, key=lambda q: float(np.sum(mod.residual(q) ** 2)))   # the light: the best of a few
    lo = np.array([lc[0] - 0.3 * r0 - 1, lc[1] - 0.3 * r0 - 1, 0.8 * r0, np.log(0.1), -0.2, q[5] - 2 * np.pi])
    hi = np.array([lc[0] + 0.3 * r0 + 1, lc[1] + 0.3 * r0 + 1, 1.2 * r0, np.log(4.0), np.pi + 0.2, q[5] + 2 * np.pi])
    for k in range(rounds):              # fit, down-weight what the model cannot explain, refit
        sol = least_squares(mod.residual, q, bounds=(lo, hi), x_scale=0.1, diff_step=1e-3, max_nfev=max_nfev)
        q = sol.x
        if k + 1 < rounds:
            res = np.linalg.norm(sol.fun.reshape(-1, 3), axis=1) / np.sqrt(mod.weights)
            u = res / (4.685 * max(1.0, 1.4826 * float(np.median(res))))
            mod.weights = np.where(u < 1, (1 - u * u) ** 2, 0.0) + 1e-6
    rms = float(np.sqrt(np.mean(sol.fun ** 2)))
    coef = mod.coef(q)
    shade, flat = np.linalg.norm(coef[1]), np.linalg.norm(coef[0] - coef[2])
    contrast = float(np.linalg.norm(coef[0] + 0.5 * coef[1] - coef[2]))
    if shade < MIN_SHADING * (shade + flat):         # an evenly lit (or flat-coloured) ball: no bias to take off
        return ShadedFit(np.zeros(2), float(q[2]), float(np.exp(q[3])), _light(q[4], q[5]), rms, False, contrast)
    model = mod.render(q, coef)
    b = find_ball(model, lc, r0, max(1.5, 0.3 * r0), radius_sd=0.12)
    offset = b.centre - q[:2]
    ok = bool(b.status == "ok" and np.linalg.norm(offset) <= MAX_OFFSET * max(1.0, 0.1 * r0))
    return ShadedFit(offset if ok else np.zeros(2), float(q[2]), float(np.exp(q[3])), _light(q[4], q[5]), rms, ok,
                     contrast)


@dataclasses.dataclass
class ModelBall:
    centre: np.ndarray      # (2,) px, the model ball's centre
    radius: float           # px
    blur: float             # px
    rms: float              # grey levels per channel, the model's misfit
    contrast: float         # grey levels, the ball's lit part against its background
    ok: bool


def fit_lit_ball(image_f: np.ndarray, guess, radius: float, span: float, grow: float = 1.0,
                 blur0: float = 0.8, max_nfev: int = 30) -> ModelBall:
    """The centre of a lit, blurred ball near ``guess`` (within ``span`` px) whose radius is
    between ``radius`` and ``grow`` times it (grow 1: fixed): this module's model (disc +
    Lambertian shading + a background in angle) fitted to the image.

    A ball lit from one side in dim light shows a lit cap, whose outline is smaller than the
    ball and off its centre toward the light; the model has the cap and the dim rest of the
    ball, so its centre is the ball's (labrig.calibrate.finding uses it where the outline fit
    found a smaller outline than predicted). ``ok`` is False when the window leaves the image
    or the centre ends on the span's bound."""
    c0 = np.asarray(guess, float)
    r0 = float(radius)
    r1 = r0 * max(1.0, grow)
    fail = ModelBall(c0, r0, blur0, float("nan"), 0.0, False)
    got = _window_model(image_f, c0, r1 + span, r0, blur0)
    if got is None:
        return fail
    mod, lc, x0, y0 = got
    free = r1 > r0 * 1.001

    def full(q):
        return np.r_[q[:2], q[2], q[3:]] if free else np.r_[q[:2], r0, q[2:]]

    def res(q):
        return mod.residual(full(q))

    ls0 = float(np.log(max(blur0, 0.3)))
    rs = (np.sqrt(r0 * r1),) if free else ()
    starts = [np.array([lc[0] + dx, lc[1] + dy, *rs, ls0, th, ph])
              for dx in (-0.5 * span, 0.0, 0.5 * span) for dy in (-0.5 * span, 0.0, 0.5 * span)
              for th in (0.0, 0.8) for ph in (np.arange(4) * np.pi / 2 if th > 0 else (0.0,))]
    q = min(starts, key=lambda q: float(np.sum(res(q) ** 2)))
    lo = np.array([lc[0] - span, lc[1] - span, *((r0,) if free else ()), np.log(0.1), -0.2, q[-1] - 2 * np.pi])
    hi = np.array([lc[0] + span, lc[1] + span, *((r1,) if free else ()), np.log(4.0), np.pi + 0.2, q[-1] + 2 * np.pi])
    sol = least_squares(res, q, bounds=(lo, hi), x_scale=0.1, diff_step=1e-3, max_nfev=max_nfev)
    qf = full(sol.x)
    coef = mod.coef(qf)
    contrast = float(np.linalg.norm(coef[0] + 0.5 * coef[1] - coef[2]))
    rms = float(np.sqrt(np.mean(sol.fun ** 2)))
    at_edge = bool(np.any(np.abs(qf[:2] - lc) > span - 1e-3))
    return ModelBall(qf[:2] + [x0, y0], float(qf[2]), float(np.exp(qf[3])), rms, contrast, not at_edge)
