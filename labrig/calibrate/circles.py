"""Circles through edge points: a weighted least-squares fit, and the circle most points agree on.

Why this module exists: the ball finder (labrig.calibrate.ball_finder) fits a circle to one edge per
ray about a ball. Where part of the ball's rim merges with a column of its own colour, the edges
on those rays lie on the column's edge, farther out, in a coherent arc that a robust fit of all
the points keeps; the circle through three edges spread round the ball that most edges lie on,
of about the size the camera predicts, is the ball's. Pure geometry, no image.
"""
from __future__ import annotations

import numpy as np


def fit_circle(p: np.ndarray, w: np.ndarray, c0, r0: float):
    """Weighted geometric circle fit (Gauss-Newton from c0, r0): (centre, radius)."""
    c, r = np.array(c0, float), float(r0)
    for _ in range(6):
        d = p - c
        rho = np.linalg.norm(d, axis=1)
        rho = np.where(rho < 1e-9, 1e-9, rho)
        res = rho - r
        J = np.c_[-d / rho[:, None], -np.ones(len(p))]
        A = J.T @ (J * w[:, None])
        if abs(np.linalg.det(A)) < 1e-9 * max(1.0, float(np.trace(A))) ** 3:
            break
        delta = np.linalg.solve(A, -J.T @ (w * res))
        c, r = c + delta[:2], r + delta[2]
        if np.abs(delta).max() < 1e-4:
            break
    return c, r


def triple_circles(p: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Circles (centres (T, 2), radii (T,)) through triples of ray edges spread round the
    ball (rays i, i + s, i + 2s for s = n/3, n/4, n/6), triples of rays with an edge only."""
    n = len(p)
    idx = np.arange(n)
    tri = np.concatenate([np.stack([idx, (idx + s) % n, (idx + 2 * s) % n], 1)
                          for s in sorted({n // 3, n // 4, n // 6}) if s > 0])
    tri = tri[ok[tri].all(axis=1)]
    a, b, c = p[tri[:, 0]], p[tri[:, 1]], p[tri[:, 2]]
    d = 2.0 * (a[:, 0] * (b[:, 1] - c[:, 1]) + b[:, 0] * (c[:, 1] - a[:, 1]) + c[:, 0] * (a[:, 1] - b[:, 1]))
    good = np.abs(d) > 1e-6
    a, b, c, d = a[good], b[good], c[good], d[good]
    na, nb, nc = (a * a).sum(1), (b * b).sum(1), (c * c).sum(1)
    ux = (na * (b[:, 1] - c[:, 1]) + nb * (c[:, 1] - a[:, 1]) + nc * (a[:, 1] - b[:, 1])) / d
    uy = (na * (c[:, 0] - b[:, 0]) + nb * (a[:, 0] - c[:, 0]) + nc * (b[:, 0] - a[:, 0])) / d
    cen = np.c_[ux, uy]
    return cen, np.linalg.norm(a - cen, axis=1)


def consensus_circle(p: np.ndarray, ok: np.ndarray, r: float, band: float, g, reach: float, tol: float,
                     beat: int):
    """(centre, radius) of the circle through three of the points p (n, 2) (rows with ok) whose radius
    is within ``band`` (share) of r and centre within ``reach`` of g, that the most points lie on
    (within tol px), refitted on those points, when they are more than ``beat``; else None."""
    cen, rad = triple_circles(p, ok)
    keep = (np.abs(rad / r - 1.0) < band) & (np.linalg.norm(cen - np.asarray(g, float), axis=1) <= reach)
    if not keep.any():
        return None
    cen, rad = cen[keep], rad[keep]
    d = np.abs(np.linalg.norm(p[None] - cen[:, None], axis=-1) - rad[:, None])
    on = (d < tol) & ok[None]
    k = int(np.argmax(on.sum(axis=1)))
    if on[k].sum() <= beat:
        return None
    return fit_circle(p[on[k]], np.ones(int(on[k].sum())), cen[k], rad[k])
