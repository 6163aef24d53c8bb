"""Viewport and downscaling maths for showing camera frames in terminal cells (numpy, no textual).

A terminal cell shows two vertical pixels with the upper half block '▀'
(foreground = upper pixel, background = lower pixel), so a widget of
``cols x rows`` cells is a raster of ``cols x 2*rows`` square-ish pixels.
:class:`Viewport` maps between image pixels (labrig convention: 0-based,
upper-left origin, x right, y down) and that raster at a zoom level:
zoom 1 fits the whole image, higher zooms show a part of it, down to
several raster pixels per image pixel (full resolution and beyond).
:func:`render_raster` cuts the visible part and resamples it by area
averaging (cv2.INTER_AREA) when shrinking, nearest neighbour when growing.
"""
from __future__ import annotations

import dataclasses

import cv2
import numpy as np

MAX_PIXEL_SCALE = 8.0
"""Largest zoom, in raster pixels per image pixel."""


@dataclasses.dataclass(frozen=True)
class Viewport:
    """Which part of a ``img_w x img_h`` image a ``cols x rows`` cell grid shows.

    ``cx, cy`` is the image point at the centre of the view; ``zoom`` >= 1
    multiplies the fit-to-widget scale.
    """
    img_w: int
    img_h: int
    cols: int
    rows: int
    zoom: float = 1.0
    cx: float | None = None
    cy: float | None = None

    def __post_init__(self):
        if self.img_w <= 0 or self.img_h <= 0:
            raise ValueError(f"image size must be positive, got {self.img_w}x{self.img_h}")
        if self.cols <= 0 or self.rows <= 0:
            raise ValueError(f"cell grid must be positive, got {self.cols}x{self.rows}")
        z = float(min(max(self.zoom, 1.0), self.max_zoom))
        object.__setattr__(self, "zoom", z)
        cx = self.img_w / 2 if self.cx is None else float(self.cx)
        cy = self.img_h / 2 if self.cy is None else float(self.cy)
        vw, vh = self.view_size
        cx = min(max(cx, vw / 2), self.img_w - vw / 2) if vw < self.img_w else self.img_w / 2
        cy = min(max(cy, vh / 2), self.img_h - vh / 2) if vh < self.img_h else self.img_h / 2
        object.__setattr__(self, "cx", cx)
        object.__setattr__(self, "cy", cy)

    @property
    def fit_scale(self) -> float:
        """Raster pixels per image pixel at zoom 1 (the whole image fits)."""
        return min(self.cols / self.img_w, 2 * self.rows / self.img_h)

    @property
    def max_zoom(self) -> float:
        return max(1.0, MAX_PIXEL_SCALE / self.fit_scale)

    @property
    def scale(self) -> float:
        """Raster pixels per image pixel at this zoom."""
        return self.fit_scale * self.zoom

    @property
    def view_size(self) -> tuple[float, float]:
        """Width and height (image pixels) the whole cell grid spans."""
        return self.cols / self.scale, 2 * self.rows / self.scale

    @property
    def origin(self) -> tuple[float, float]:
        """Image point at the upper-left corner of the cell grid."""
        vw, vh = self.view_size
        return self.cx - vw / 2, self.cy - vh / 2

    def image_rect(self) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1) of the visible image part, clipped to the image."""
        ox, oy = self.origin
        vw, vh = self.view_size
        x0, y0 = max(0, int(np.floor(ox))), max(0, int(np.floor(oy)))
        x1, y1 = min(self.img_w, int(np.ceil(ox + vw))), min(self.img_h, int(np.ceil(oy + vh)))
        return x0, y0, max(x1, x0 + 1), max(y1, y0 + 1)

    def to_raster(self, x: float, y: float) -> tuple[float, float]:
        """Image pixel -> raster position (column, raster row = 2 * cell row)."""
        ox, oy = self.origin
        return (x + 0.5 - ox) * self.scale, (y + 0.5 - oy) * self.scale

    def to_cell(self, x: float, y: float) -> tuple[int, int]:
        """Image pixel -> (column, row) of the cell showing it."""
        rx, ry = self.to_raster(x, y)
        return int(np.floor(rx)), int(np.floor(ry / 2))

    def from_cell(self, col: float, row: float) -> tuple[float, float]:
        """Centre of cell (col, row) -> image pixel."""
        ox, oy = self.origin
        return ox + (col + 0.5) / self.scale - 0.5, oy + (2 * row + 1) / self.scale - 0.5

    def from_raster(self, rx: float, ry: float) -> tuple[float, float]:
        """Raster position (column, raster row) -> image pixel."""
        ox, oy = self.origin
        return ox + rx / self.scale - 0.5, oy + ry / self.scale - 0.5

    def zoomed(self, factor: float, cx: float | None = None, cy: float | None = None) -> "Viewport":
        return dataclasses.replace(self, zoom=self.zoom * factor,
                                   cx=self.cx if cx is None else cx, cy=self.cy if cy is None else cy)

    def panned(self, dx: float, dy: float) -> "Viewport":
        return dataclasses.replace(self, cx=self.cx + dx, cy=self.cy + dy)

    def resized(self, cols: int, rows: int) -> "Viewport":
        return dataclasses.replace(self, cols=cols, rows=rows)


def as_rgb(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 from an (H, W) grey or (H, W, 3) uint8 image."""
    img = np.asarray(image)
    if img.dtype != np.uint8:
        raise ValueError(f"images must be uint8, got {img.dtype}")
    if img.ndim == 2:
        return np.repeat(img[:, :, None], 3, axis=2)
    if img.ndim == 3 and img.shape[2] == 3:
        return img
    raise ValueError(f"images must be (H, W) or (H, W, 3), got shape {img.shape}")


def render_raster(image: np.ndarray, view: Viewport) -> np.ndarray:
    """(2*rows, cols, 3) uint8 raster of what ``view`` shows; outside the image is black."""
    img = as_rgb(image)
    if img.shape[:2] != (view.img_h, view.img_w):
        raise ValueError(f"viewport is for {view.img_w}x{view.img_h}, image is {img.shape[1]}x{img.shape[0]}")
    out = np.zeros((2 * view.rows, view.cols, 3), np.uint8)
    x0, y0, x1, y1 = view.image_rect()
    (c0, r0), (c1, r1) = view.to_raster(x0 - 0.5, y0 - 0.5), view.to_raster(x1 - 0.5, y1 - 0.5)
    c0, r0 = max(0, int(round(c0))), max(0, int(round(r0)))
    c1, r1 = min(view.cols, int(round(c1))), min(2 * view.rows, int(round(r1)))
    if c1 <= c0 or r1 <= r0:
        return out
    part = np.ascontiguousarray(img[y0:y1, x0:x1])
    shrink = (c1 - c0) < part.shape[1] or (r1 - r0) < part.shape[0]
    out[r0:r1, c0:c1] = cv2.resize(part, (c1 - c0, r1 - r0),
                                   interpolation=cv2.INTER_AREA if shrink else cv2.INTER_NEAREST)
    return out
