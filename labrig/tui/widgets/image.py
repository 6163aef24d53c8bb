"""ImageView: a camera frame in terminal cells, with zoom, pan, a cursor and overlaid markers.

Each cell is the upper half block '▀' in true colour: foreground = upper
pixel, background = lower pixel, so it works over any SSH connection.
The frame is downscaled to the widget by area averaging (widgets/raster.py);
zooming in shows full resolution. Markers (calibration balls, paws) are
drawn on top: '●' filled (a paw seen by its own cameras, a named marker),
'○' hollow (a position remapped from the other side, an unnamed detection).
The cursor '╋' is what keys move and what clicks set; screens read
``cursor`` (image pixels) to mark markers or correct paws.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from rich.color import Color
from rich.segment import Segment
from rich.style import Style
from textual.binding import Binding
from textual.events import Click, MouseScrollDown, MouseScrollUp, Resize
from textual.message import Message
from textual.strip import Strip
from textual.widget import Widget

from labrig.tui.widgets.raster import Viewport, as_rgb, render_raster


@dataclasses.dataclass(frozen=True)
class Marker:
    """Something drawn on the image at pixel (x, y): a paw, a calibration ball."""
    x: float
    y: float
    color: tuple[int, int, int] = (255, 255, 0)
    filled: bool = True
    label: str = ""


def _style(fg, bg) -> Style:
    return Style(color=Color.from_rgb(*map(int, fg)), bgcolor=Color.from_rgb(*map(int, bg)))


class ImageView(Widget, can_focus=True):
    """Shows one (H, W) or (H, W, 3) uint8 image; arrows move the cursor, +/- zoom, 0 fits."""

    DEFAULT_CSS = """
    ImageView { height: 1fr; width: 1fr; min-height: 4; }
    ImageView:focus { background: $boost; }
    """
    BINDINGS = [
        Binding("plus,equals_sign", "zoom(2.0)", "Zoom in", key_display="+", show=False),
        Binding("minus", "zoom(0.5)", "Zoom out", key_display="-", show=False),
        Binding("0", "fit", "Fit", show=False),
        Binding("left", "move(-1, 0)", "Cursor", show=False),
        Binding("right", "move(1, 0)", show=False),
        Binding("up", "move(0, -1)", show=False),
        Binding("down", "move(0, 1)", show=False),
        Binding("shift+left", "move(-8, 0)", show=False),
        Binding("shift+right", "move(8, 0)", show=False),
        Binding("shift+up", "move(0, -8)", show=False),
        Binding("shift+down", "move(0, 8)", show=False),
    ]

    class Clicked(Message):
        """The user clicked image pixel (x, y) (also sets the cursor)."""

        def __init__(self, view: "ImageView", x: float, y: float) -> None:
            super().__init__()
            self.view, self.x, self.y = view, x, y

        @property
        def control(self) -> "ImageView":
            return self.view

    def __init__(self, image: np.ndarray | None = None, *, name=None, id=None, classes=None) -> None:
        super().__init__(name=name, id=id, classes=classes)
        self._image: np.ndarray | None = None
        self._view: Viewport | None = None
        self._lines: list[Strip] | None = None
        self.markers: list[Marker] = []
        self.cursor: tuple[float, float] | None = None
        self.caption = ""
        if image is not None:
            self.set_image(image)

    # ---- state ---------------------------------------------------------------
    @property
    def image(self) -> np.ndarray | None:
        return self._image

    @property
    def viewport(self) -> Viewport | None:
        return self._view

    def set_image(self, image: np.ndarray | None, keep_view: bool = True) -> None:
        """Show ``image`` (None clears); the zoom and centre are kept when the size is unchanged."""
        old = self._image
        self._image = None if image is None else as_rgb(image)
        if self._image is None:
            self._view = None
        elif not (keep_view and old is not None and old.shape == self._image.shape and self._view):
            h, w = self._image.shape[:2]
            self._view = Viewport(w, h, max(self.size.width, 1), max(self.size.height, 1))
        self._changed()

    def set_markers(self, markers: list[Marker]) -> None:
        self.markers = list(markers)
        self._changed()

    def set_cursor(self, x: float, y: float, follow: bool = True) -> None:
        if self._image is None:
            return
        h, w = self._image.shape[:2]
        self.cursor = (float(min(max(x, 0), w - 1)), float(min(max(y, 0), h - 1)))
        if follow and self._view is not None:
            col, row = self._view.to_cell(*self.cursor)
            if not (0 <= col < self._view.cols and 0 <= row < self._view.rows):
                self._view = dataclasses.replace(self._view, cx=self.cursor[0], cy=self.cursor[1])
        self._changed()

    def zoom_to(self, factor: float, x: float | None = None, y: float | None = None) -> None:
        if self._view is not None:
            self._view = self._view.zoomed(factor, x, y)
            self._changed()

    def _changed(self) -> None:
        self._lines = None
        self.refresh()

    # ---- actions and events --------------------------------------------------
    def action_zoom(self, factor: float) -> None:
        if self.cursor is not None:
            self.zoom_to(factor, *self.cursor)
        else:
            self.zoom_to(factor)

    def action_fit(self) -> None:
        if self._view is not None:
            self._view = dataclasses.replace(self._view, zoom=1.0, cx=None, cy=None)
            self._changed()

    def action_move(self, dx: int, dy: int) -> None:
        if self._view is None:
            return
        # one cell per press at fit zoom, one image pixel when zoomed to full resolution
        sx, sy = max(1.0, 1.0 / self._view.scale), max(1.0, 2.0 / self._view.scale)
        x, y = self.cursor if self.cursor is not None else (self._view.cx, self._view.cy)
        self.set_cursor(x + dx * sx, y + dy * sy)

    def on_resize(self, event: Resize) -> None:
        if self._view is not None:
            self._view = self._view.resized(max(event.size.width, 1), max(event.size.height, 1))
        self._changed()

    def on_click(self, event: Click) -> None:
        if self._view is None:
            return
        x, y = self._view.from_cell(event.x, event.y)
        self.set_cursor(x, y, follow=False)
        self.post_message(self.Clicked(self, *self.cursor))

    def on_mouse_scroll_up(self, event: MouseScrollUp) -> None:
        if self._view is not None:
            self.zoom_to(1.25, *self._view.from_cell(event.x, event.y))
            event.stop()

    def on_mouse_scroll_down(self, event: MouseScrollDown) -> None:
        if self._view is not None:
            self.zoom_to(0.8)
            event.stop()

    # ---- rendering -----------------------------------------------------------
    def _render_lines(self) -> list[Strip]:
        w, h = self.size.width, self.size.height
        if self._image is None or self._view is None or w <= 0 or h <= 0:
            text = (self.caption or "no image")[:max(w, 0)]
            blank = [Strip([Segment(" " * w)], w) for _ in range(max(h, 0))]
            if blank:
                blank[h // 2] = Strip([Segment(text.center(w))], w)
            return blank
        if (self._view.cols, self._view.rows) != (w, h):
            self._view = self._view.resized(w, h)
        view = self._view
        ras = render_raster(self._image, view)
        top, bot = ras[0::2], ras[1::2]
        cells: list[list[tuple[str, Style]]] = [
            [("▀", _style(top[r, c], bot[r, c])) for c in range(w)] for r in range(h)]
        for m in self.markers:
            col, row = view.to_cell(m.x, m.y)
            if 0 <= col < w and 0 <= row < h:
                bg = (top[row, col].astype(int) + bot[row, col]) // 2
                cells[row][col] = ("●" if m.filled else "○", _style(m.color, bg) + Style(bold=True))
                for i, ch in enumerate(m.label):
                    if 0 <= col + 1 + i < w:
                        cells[row][col + 1 + i] = (ch, _style(m.color, (0, 0, 0)))
        if self.cursor is not None:
            col, row = view.to_cell(*self.cursor)
            if 0 <= col < w and 0 <= row < h:
                cells[row][col] = ("╋", _style((255, 64, 255), (0, 0, 0)) + Style(bold=True))
        if self.caption:
            for i, ch in enumerate(self.caption[:w]):
                cells[0][i] = (ch, _style((255, 255, 255), (0, 0, 0)))
        return [Strip([Segment(ch, st) for ch, st in row], w) for row in cells]

    def render_line(self, y: int) -> Strip:
        if self._lines is None or len(self._lines) != self.size.height:
            self._lines = self._render_lines()
        return self._lines[y] if 0 <= y < len(self._lines) else Strip.blank(self.size.width)
