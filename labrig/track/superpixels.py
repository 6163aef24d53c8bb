"""Superpixels of a small sub-image, behind one small interface.

The superpixel step dominates the tracker's time (performance-floors.md:
scikit-image's slic ~6.6 ms per 140x80 crop). :class:`SkimageSlic` is the
reference implementation; :class:`NumbaSlic` is labrig's own SLIC (Achanta et
al. 2012: k-means in Lab + position on a regular grid, 2S x 2S search window,
then connectivity enforcement) compiled with numba, which is several times
faster on crops. Both return labels 0..K-1 (dense, int32) of shape (H, W).
Choose with ``make_superpixels(name)``; the benchmark measures both.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
from numba import njit

from labrig.errors import TrackingError


class SkimageSlic:
    """scikit-image's slic (Lab, sigma 1, compactness as given): the reference."""
    name = "skimage"

    def segment(self, rgb: np.ndarray, n_segments: int, compactness: float = 8.0,
                sigma: float = 1.0) -> np.ndarray:
        from skimage.segmentation import slic
        _check(rgb)
        labels = slic(rgb, n_segments=max(1, int(n_segments)), compactness=compactness,
                      sigma=sigma, start_label=0, channel_axis=-1, convert2lab=True)
        return _dense(labels)


class NumbaSlic:
    """labrig's SLIC in numba: same parameters and output as :class:`SkimageSlic`."""
    name = "numba"

    def __init__(self, n_iter: int = 6, min_size_factor: float = 0.25) -> None:
        self.n_iter = int(n_iter)
        self.min_size_factor = float(min_size_factor)

    def segment(self, rgb: np.ndarray, n_segments: int, compactness: float = 8.0,
                sigma: float = 1.0) -> np.ndarray:
        _check(rgb)
        img = rgb.astype(np.float32) * np.float32(1.0 / 255.0) if rgb.dtype == np.uint8 \
            else np.ascontiguousarray(rgb, dtype=np.float32)
        if sigma > 0:
            img = cv2.GaussianBlur(img, (0, 0), sigma)
        lab = cv2.cvtColor(img, cv2.COLOR_RGB2Lab)            # L 0..100, a/b ~ -127..127 (as skimage)
        H, W = lab.shape[:2]
        n = max(1, int(n_segments))
        step = math.sqrt(H * W / n)
        ny = max(1, int(round(H / step)))
        nx = max(1, int(round(W / step)))
        centers = _grid_centers(lab, ny, nx)
        labels = _kmeans(lab, centers, step, float(compactness), self.n_iter)
        min_size = max(1, int(self.min_size_factor * H * W / (ny * nx)))
        return _connect(labels, min_size)


def make_superpixels(name: str = "numba") -> "NumbaSlic | SkimageSlic":
    """A superpixel implementation by name: 'numba' (default, fast) or 'skimage' (reference)."""
    if name == "numba":
        return NumbaSlic()
    if name == "skimage":
        return SkimageSlic()
    raise TrackingError(f"unknown superpixel implementation {name!r}; expected 'numba' or 'skimage'")


def _check(rgb: np.ndarray) -> None:
    if not isinstance(rgb, np.ndarray) or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise TrackingError(f"superpixels need an (H, W, 3) RGB image, got {getattr(rgb, 'shape', None)}")
    if rgb.shape[0] < 2 or rgb.shape[1] < 2:
        raise TrackingError(f"sub-image too small for superpixels: {rgb.shape[:2]}")


def _dense(labels: np.ndarray) -> np.ndarray:
    _, inv = np.unique(labels, return_inverse=True)
    return inv.reshape(labels.shape).astype(np.int32)


def _grid_centers(lab: np.ndarray, ny: int, nx: int) -> np.ndarray:
    H, W = lab.shape[:2]
    ys = (np.arange(ny) + 0.5) * H / ny
    xs = (np.arange(nx) + 0.5) * W / nx
    yy, xx = np.meshgrid(ys, xs, indexing="ij")
    yy, xx = yy.ravel(), xx.ravel()
    col = lab[yy.astype(int), xx.astype(int)]
    return np.column_stack([yy, xx, col]).astype(np.float64)


@njit(cache=True, fastmath=True)
def _kmeans(lab: np.ndarray, centers: np.ndarray, step: float, compactness: float,
            n_iter: int) -> np.ndarray:
    H, W = lab.shape[0], lab.shape[1]
    K = centers.shape[0]
    labels = np.full((H, W), -1, np.int32)
    dist = np.empty((H, W), np.float64)
    wspace = (compactness / step) ** 2
    r = int(math.ceil(step))
    sums = np.zeros((K, 6), np.float64)
    for _ in range(n_iter):
        dist[:, :] = np.inf
        for k in range(K):
            cy, cx = centers[k, 0], centers[k, 1]
            y0 = max(0, int(cy) - r); y1 = min(H, int(cy) + r + 1)
            x0 = max(0, int(cx) - r); x1 = min(W, int(cx) + r + 1)
            cl, ca, cb = centers[k, 2], centers[k, 3], centers[k, 4]
            for y in range(y0, y1):
                dy = (y - cy) * (y - cy)
                for x in range(x0, x1):
                    d0 = lab[y, x, 0] - cl; d1 = lab[y, x, 1] - ca; d2 = lab[y, x, 2] - cb
                    d = d0 * d0 + d1 * d1 + d2 * d2 + (dy + (x - cx) * (x - cx)) * wspace
                    if d < dist[y, x]:
                        dist[y, x] = d
                        labels[y, x] = k
        sums[:, :] = 0.0
        for y in range(H):
            for x in range(W):
                k = labels[y, x]
                if k >= 0:
                    sums[k, 0] += y; sums[k, 1] += x
                    sums[k, 2] += lab[y, x, 0]; sums[k, 3] += lab[y, x, 1]; sums[k, 4] += lab[y, x, 2]
                    sums[k, 5] += 1.0
        for k in range(K):
            if sums[k, 5] > 0:
                for j in range(5):
                    centers[k, j] = sums[k, j] / sums[k, 5]
    return labels


@njit(cache=True)
def _connect(labels: np.ndarray, min_size: int) -> np.ndarray:
    """Relabel 4-connected segments densely; merge segments smaller than min_size into a neighbour."""
    H, W = labels.shape
    out = np.full((H, W), -1, np.int32)
    qy = np.empty(H * W, np.int32)
    qx = np.empty(H * W, np.int32)
    dy4 = (-1, 1, 0, 0)
    dx4 = (0, 0, -1, 1)
    n = 0
    for sy in range(H):
        for sx in range(W):
            if out[sy, sx] >= 0:
                continue
            lab0 = labels[sy, sx]
            adj = -1                      # an already-labelled neighbour of the seed
            for d in range(4):
                yy = sy + dy4[d]; xx = sx + dx4[d]
                if 0 <= yy < H and 0 <= xx < W and out[yy, xx] >= 0:
                    adj = out[yy, xx]
            head = 0; tail = 1
            qy[0] = sy; qx[0] = sx
            out[sy, sx] = n
            while head < tail:
                y = qy[head]; x = qx[head]; head += 1
                for d in range(4):
                    yy = y + dy4[d]; xx = x + dx4[d]
                    if 0 <= yy < H and 0 <= xx < W and out[yy, xx] < 0 and labels[yy, xx] == lab0:
                        out[yy, xx] = n
                        qy[tail] = yy; qx[tail] = xx; tail += 1
            if tail < min_size and adj >= 0:
                for i in range(tail):
                    out[qy[i], qx[i]] = adj
            else:
                n += 1
    return out
