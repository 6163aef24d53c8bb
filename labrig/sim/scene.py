"""Projection, painter's order, rasterisation and occlusion of the mouse primitives.

Why this module exists: the ground-truth visibility of a paw must be the
renderer's own occlusion, not a separate guess. Both use :func:`project_scene`
(image conics of the ellipsoids, image segments of the capsules, and one
painter's order per frame), and a paw counts as visible in a camera exactly
when the pixel holding its centre is drawn by the paw itself, i.e. no
primitive painted later covers that pixel (:func:`paw_visibility`). The
rasteriser (:func:`draw_frame`) fills the pixels whose centres satisfy the same
inside-tests, so the two agree pixel for pixel.

Painter's order: primitives are painted far to near by the depth of their
nearest point along the optical axis (ellipsoid: centre depth minus its extent
along the axis; capsule: nearest end minus radius). A leg is painted just
before its own paw. This is what makes a front paw tucked under the chest in
early swing disappear behind the body ("hidden paw") in the camera on its side.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.sim.geometry import Camera, conic_bbox, conic_value, distort_normalised, ellipsoid_conics, segment_distance
from labrig.sim.mouse import Primitives


@dataclasses.dataclass
class ProjectedScene:
    conics: np.ndarray        # (F, E, 3, 3), inside <=> h^T C h <= 0, -1 at the centre
    seg_a: np.ndarray         # (F, S, 2) pixels
    seg_b: np.ndarray         # (F, S, 2)
    seg_r: np.ndarray         # (F, S) radius in pixels
    rank: np.ndarray          # (F, E + S) position in the painting order (0 = painted first)
    in_front: np.ndarray      # (F,) every primitive lies in front of the camera


def project_scene(cam: Camera, prims: Primitives) -> ProjectedScene:
    P = cam.P
    r3 = cam.R[2]
    depth_c = cam.depth(prims.e_centre)                                   # (F, E)
    extent = np.linalg.norm(np.einsum("feij,i->fej", prims.e_axes, r3), axis=-1)
    e_key = depth_c - extent
    da, db = cam.depth(prims.c_a), cam.depth(prims.c_b)                   # (F, S)
    c_key = np.minimum(da, db) - prims.c_radius
    legs = prims.leg_of >= 0
    paw_keys = e_key[:, prims.paw_index]                                  # (F, 4)
    c_key[:, legs] = paw_keys[:, prims.leg_of[legs]] + 1e-6
    key = np.concatenate([e_key, c_key], axis=1)
    order = np.argsort(-key, axis=1, kind="stable")
    rank = np.argsort(order, axis=1)
    conics = ellipsoid_conics(P, prims.e_centre, prims.e_axes)
    seg_a = cam.project(prims.c_a, distort=False)
    seg_b = cam.project(prims.c_b, distort=False)
    f = cam.K[0, 0]
    seg_r = f * prims.c_radius / np.maximum(0.5 * (da + db), 1e-6)
    in_front = np.all(depth_c - extent > 1.0, axis=1) & np.all(np.minimum(da, db) > 1.0, axis=1)
    return ProjectedScene(conics, seg_a, seg_b, seg_r, rank, in_front)


def covers(proj: ProjectedScene, pix: np.ndarray) -> np.ndarray:
    """(F, K, N) bool: does primitive k cover integer pixel pix[f, n] (pix (F, N, 2))?"""
    pix = np.asarray(pix, float)
    q = conic_value(proj.conics[:, :, None], pix[:, None])                # (F, E, N)
    d = segment_distance(pix[:, None], proj.seg_a[:, :, None], proj.seg_b[:, :, None])
    return np.concatenate([q <= 0.0, d <= proj.seg_r[:, :, None]], axis=1)


def paw_visibility(cam: Camera, proj: ProjectedScene, prims: Primitives, uv: np.ndarray) -> np.ndarray:
    """(F, 4) bool: paw centre pixel round(uv) is inside the image and painted by the paw itself.

    uv: (F, 4, 2) undistorted (pinhole) pixel positions of the paw centres.
    """
    pix = np.rint(uv)
    inside = ((pix[..., 0] >= 0) & (pix[..., 0] < cam.width) & (pix[..., 1] >= 0) & (pix[..., 1] < cam.height))
    cov = covers(proj, pix)                           # (F, K, 4)
    own = cov[:, prims.paw_index, np.arange(4)]                           # (F, 4)
    paw_rank = proj.rank[:, prims.paw_index]                              # (F, 4)
    later = proj.rank[:, :, None] > paw_rank[:, None, :]                  # (F, K, 4)
    hidden = np.any(cov & later, axis=1)
    return inside & own & ~hidden & proj.in_front[:, None]


OUTLINE_STEPS = 4         # secant steps to the distorted outline's bottom below its centre (converged to 1e-9 px)


def paw_outline_tips(cam: Camera, prims: Primitives) -> np.ndarray:
    """(F, 4, 2) each paw's 2D tip in ``cam``: the bottom of the paw's image outline, straight below the
    outline's centre (image y is down), with the camera's lens distortion if it has one.

    This is the tip "as each camera sees it" (issue 12, part 2; labrig/track/README.md): the outline is
    the rendered ellipse of the paw's ellipsoid (the conic :func:`fill_conic` paints, unoccluded), distorted
    as :meth:`labrig.sim.rig.SimRig.render_rgb` distorts the image. It differs from the projection of the
    3D sole point (:func:`labrig.sim.mouse.paw_tips`) by a constant of each camera's view (0.2-1.3 px):
    the sole lies on the outline only for a camera level with it. The outline's lowest point is not used:
    the paw's outline is tilted in every camera (the belt's lines are), and its lowest point lies at one
    end of the paw, up to ~4 px along the belt from below its centre, at the front or back by the
    camera's tilt.
    """
    idx = prims.paw_index
    C = ellipsoid_conics(cam.P, prims.e_centre[:, idx], prims.e_axes[:, idx])       # (F, 4, 3, 3)
    M, b = C[..., :2, :2], C[..., :2, 2]
    centre = -np.linalg.solve(M, b[..., None])[..., 0]                                  # (F, 4, 2)
    k = C[..., 2, 2] + np.einsum("...i,...i->...", b, centre)                          # value at the centre
    w, V = np.linalg.eigh(M / -k[..., None, None])
    L = V / np.sqrt(w)[..., None, :]                                                   # outline = centre + L (cos t, sin t)
    f = np.array([cam.K[0, 0], cam.K[1, 1]])
    c0 = np.array([cam.K[0, 2], cam.K[1, 2]])

    def image(uv):                                                                     # pinhole -> image pixels
        return distort_normalised((uv - c0) / f, cam.k1) * f + c0 if cam.k1 else uv

    def outline(t):                                                                    # t (F, 4, N) -> (F, 4, N, 2)
        return image(centre[..., None, :] + np.einsum("...ij,...nj->...ni", L,
                                                      np.stack([np.cos(t), np.sin(t)], -1)))

    def u_off(t):                                                                      # image u of outline(t) - centre's
        return outline(t[..., None])[..., 0, 0] - mid[..., 0]

    mid = image(centre)
    t = np.arctan2(-L[..., 0, 0], L[..., 0, 1])                                        # pinhole: u(t) = centre's u
    t = np.where(np.einsum("...j,...j->...", L[..., 1, :], np.stack([np.cos(t), np.sin(t)], -1)) < 0, t + np.pi, t)
    if cam.k1:                                                                         # secant steps onto the distorted
        ta, tb = t, t + 1e-3                                                           # outline's point below its centre
        ga, gb = u_off(ta), u_off(tb)
        for _ in range(OUTLINE_STEPS):
            tn = tb - gb * (tb - ta) / np.where(gb != ga, gb - ga, 1.0)
            ta, ga, tb, gb = tb, gb, tn, u_off(tn)
        t = tb
    return outline(t[..., None])[..., 0, :]


def _grid(u0, u1, v0, v1, width, height):
    x0, x1 = max(int(np.ceil(u0)), 0), min(int(np.floor(u1)) + 1, width)
    y0, y1 = max(int(np.ceil(v0)), 0), min(int(np.floor(v1)) + 1, height)
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, x1, y0, y1


def _conic_grid(C: np.ndarray, box) -> np.ndarray:
    """h^T C h over the pixel centres of box, separably (float64 for exact inside tests)."""
    x0, x1, y0, y1 = box
    u = np.arange(x0, x1, dtype=np.float64)
    v = np.arange(y0, y1, dtype=np.float64)
    q = np.multiply.outer(v, (2.0 * C[0, 1]) * u)
    q += (C[0, 0] * u + 2.0 * C[0, 2]) * u
    q += ((C[1, 1] * v + 2.0 * C[1, 2]) * v + C[2, 2])[:, None]
    return q


def _paint(img, labels, label, box, m, shade, colour) -> None:
    x0, x1, y0, y1 = box
    col = np.asarray(colour, np.float32)
    val = (shade.astype(np.float32)[..., None] * col).astype(np.uint8)
    np.copyto(img[y0:y1, x0:x1], val, where=m[..., None])
    if labels is not None:
        labels[y0:y1, x0:x1][m] = label


def fill_conic(img: np.ndarray, C: np.ndarray, colour, shade=(0.6, 0.4), labels=None, label=0,
               light: tuple[float, float, float] | None = None) -> None:
    """Fill the pixels whose centres lie inside the conic, shaded brighter towards its centre.

    ``light`` (dx, dy, strength): the side the light comes from in the image; the
    shading rises by up to ``strength`` towards that side of the outline.
    """
    box = _grid(*conic_bbox(C), img.shape[1], img.shape[0])
    if box is None:
        return
    q = _conic_grid(C, box)
    m = q <= 0.0
    np.negative(q, out=q)
    np.clip(q, 0.0, 1.0, out=q)
    s = shade[0] + shade[1] * np.sqrt(q)
    if light is not None and light[2] > 0:
        u0, u1, v0, v1 = conic_bbox(C)
        r = max(0.5 * (u1 - u0), 0.5 * (v1 - v0), 1.0)
        x0, x1, y0, y1 = box
        du = (np.arange(x0, x1) - 0.5 * (u0 + u1)) * (light[0] / r)
        dv = (np.arange(y0, y1) - 0.5 * (v0 + v1)) * (light[1] / r)
        s = np.clip(s * (1.0 + light[2] * np.add.outer(dv, du)), 0.0, 1.0)
    _paint(img, labels, label, box, m, s, colour)


def fill_capsule(img, a, b, r, colour, labels=None, label=0) -> None:
    """Fill the pixels whose centres lie within r of the segment a-b (a limb or tail segment)."""
    box = _grid(min(a[0], b[0]) - r, max(a[0], b[0]) + r, min(a[1], b[1]) - r, max(a[1], b[1]) + r,
                img.shape[1], img.shape[0])
    if box is None:
        return
    x0, x1, y0, y1 = box
    u = np.arange(x0, x1, dtype=np.float64) - a[0]
    v = np.arange(y0, y1, dtype=np.float64) - a[1]
    dx, dy = b[0] - a[0], b[1] - a[1]
    L2 = max(dx * dx + dy * dy, 1e-12)
    t = np.add.outer(v * (dy / L2), u * (dx / L2))
    np.clip(t, 0.0, 1.0, out=t)
    ex = u[None, :] - t * dx
    ey = v[:, None] - t * dy
    d = np.sqrt(ex * ex + ey * ey)
    m = d <= r
    s = 0.78 + 0.22 * (1.0 - d / max(r, 1e-6))
    _paint(img, labels, label, box, m, s, colour)


def darken_conic(img: np.ndarray, C: np.ndarray, strength: float) -> None:
    """Soft shadow: multiply the pixels inside the conic by 1 - strength * sqrt(depth inside)."""
    box = _grid(*conic_bbox(C), img.shape[1], img.shape[0])
    if box is None:
        return
    x0, x1, y0, y1 = box
    q = _conic_grid(C, box)
    np.negative(q, out=q)
    np.clip(q, 0.0, 1.0, out=q)
    k = (1.0 - strength * np.sqrt(q)).astype(np.float32)
    sub = img[y0:y1, x0:x1]
    sub[...] = (sub * k[..., None]).astype(np.uint8)


def draw_frame(img: np.ndarray, proj: ProjectedScene, prims: Primitives, f: int, labels=None,
               light: tuple[float, float, float] | None = None) -> None:
    """Paint frame f of the projected primitives into img (H, W, 3) in painter's order.

    labels, when given ((H, W) u8), receives 1 + primitive index for every painted pixel.
    """
    if not proj.in_front[f]:
        raise ValueError(f"frame {f}: part of the animal is behind the camera")
    E = prims.n_ellipsoids
    order = np.argsort(proj.rank[f])
    for k in order:
        if k < E:
            fill_conic(img, proj.conics[f, k], prims.e_colour[k], labels=labels, label=k + 1, light=light)
        else:
            s = k - E
            fill_capsule(img, proj.seg_a[f, s], proj.seg_b[f, s], proj.seg_r[f, s], prims.c_colour[s],
                         labels=labels, label=k + 1)


def scene_bbox(proj: ProjectedScene, f: int, width: int, height: int, margin: int = 2):
    """(x0, x1, y0, y1) pixel box holding every primitive of frame f, clipped to the image, or None."""
    boxes = [conic_bbox(C) for C in proj.conics[f]]
    a, b, r = proj.seg_a[f], proj.seg_b[f], proj.seg_r[f]
    boxes += [(min(p[0], q[0]) - s, max(p[0], q[0]) + s, min(p[1], q[1]) - s, max(p[1], q[1]) + s)
              for p, q, s in zip(a, b, r)]
    u0 = min(bx[0] for bx in boxes) - margin
    u1 = max(bx[1] for bx in boxes) + margin
    v0 = min(bx[2] for bx in boxes) - margin
    v1 = max(bx[3] for bx in boxes) + margin
    return _grid(u0, u1, v0, v1, width, height)


def shifted(proj: ProjectedScene, f: int, x0: int, y0: int) -> ProjectedScene:
    """Frame f of proj in the coordinates of a crop whose upper-left pixel is (x0, y0)."""
    T = np.array([[1.0, 0.0, x0], [0.0, 1.0, y0], [0.0, 0.0, 1.0]])
    off = np.array([x0, y0], float)
    return ProjectedScene(conics=(T.T @ proj.conics[f] @ T)[None], seg_a=(proj.seg_a[f] - off)[None],
                          seg_b=(proj.seg_b[f] - off)[None], seg_r=proj.seg_r[f][None],
                          rank=proj.rank[f][None], in_front=proj.in_front[f:f + 1])
