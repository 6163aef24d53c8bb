"""Optional terminal graphics (Kitty TGP, Sixel) for ImageView, through the textual-image package.

``labrig tui --graphics`` imports textual-image before the app starts (it
must ask the terminal for its protocol and cell size then). When the
terminal speaks a graphics protocol, :class:`GraphicsImageView` replaces
the half-block cells by real pixels: the visible part of the frame is cut
at the terminal's pixel resolution (same area-averaging raster maths),
markers and the cursor are drawn into it, and the result is handed to
textual-image. Zoom, pan, cursor and clicks behave as in ImageView.
Without a protocol, or without the package, the half blocks stay.
"""
from __future__ import annotations


import cv2
import numpy as np

from labrig.tui.widgets.image import ImageView
from labrig.tui.widgets.raster import Viewport, render_raster


def load_graphics():
    """(textual-image widget class, (cell width, height) px) when the terminal has a graphics protocol, else None.

    Call before the Textual app starts. Raises ImportError naming the package when it is missing.
    """
    try:
        import textual_image.renderable as tr
        import textual_image.widget as tw
    except ImportError as exc:
        raise ImportError("terminal graphics need the textual-image package: pip install textual-image") from exc
    if tr.Image.__name__ in ("HalfcellImage", "UnicodeImage"):
        return None
    cell = tw.get_cell_size()
    return tw.Image, (max(1, int(cell.width)), max(2, int(cell.height)))


class GraphicsImageView(ImageView):
    """ImageView drawing real pixels through a terminal graphics protocol."""

    def __init__(self, image=None, *, widget_cls, cell_px: tuple[int, int], **kw) -> None:
        self._gfx_cls, (self._cw, self._ch) = widget_cls, cell_px
        self._gfx = None
        super().__init__(image, **kw)

    def compose(self):
        self._gfx = self._gfx_cls()
        yield self._gfx

    # The viewport is kept in terminal pixels: a viewport "cell" is 1 px wide and 2 px tall.
    def _pixel_grid(self, cols: int, rows: int) -> tuple[int, int]:
        return max(cols, 1) * self._cw, max(rows * self._ch // 2, 1)

    def set_image(self, image, keep_view: bool = True) -> None:
        super().set_image(image, keep_view)
        if self._view is not None:
            self._view = self._view.resized(*self._pixel_grid(self.size.width, self.size.height))
            self._changed()

    def on_resize(self, event) -> None:
        event.prevent_default()                    # not ImageView's cell grid
        if self._view is not None:
            self._view = self._view.resized(*self._pixel_grid(event.size.width, event.size.height))
        self._changed()

    def _cell_to_image(self, col: float, row: float) -> tuple[float, float]:
        return self._view.from_raster((col + 0.5) * self._cw, (row + 0.5) * self._ch)

    def on_click(self, event) -> None:
        event.prevent_default()
        if self._view is not None:
            x, y = self._cell_to_image(event.x, event.y)
            self.set_cursor(x, y, follow=False)
            self.post_message(self.Clicked(self, *self.cursor))

    def on_mouse_scroll_up(self, event) -> None:
        event.prevent_default()
        if self._view is not None:
            self.zoom_to(1.25, *self._cell_to_image(event.x, event.y))
            event.stop()

    def action_move(self, dx: int, dy: int) -> None:
        if self._view is None:
            return
        sx = max(1.0, self._cw / self._view.scale)        # one terminal cell, or one image pixel
        sy = max(1.0, self._ch / self._view.scale)
        x, y = self.cursor if self.cursor is not None else (self._view.cx, self._view.cy)
        self.set_cursor(x + dx * sx, y + dy * sy)

    def picture(self) -> np.ndarray | None:
        """The (H, W, 3) RGB picture shown: the visible part of the frame with markers and cursor."""
        if self._image is None or self._view is None:
            return None
        view: Viewport = self._view
        pic = np.ascontiguousarray(render_raster(self._image, view))
        r = max(3, self._cw // 2)
        for m in self.markers:
            rx, ry = view.to_raster(m.x, m.y)
            centre = (int(round(rx)), int(round(ry)))
            cv2.circle(pic, centre, r, tuple(int(v) for v in m.color), -1 if m.filled else 2, cv2.LINE_AA)
            if m.label:
                cv2.putText(pic, m.label, (centre[0] + r + 2, centre[1] + r), cv2.FONT_HERSHEY_SIMPLEX,
                            0.4, tuple(int(v) for v in m.color), 1, cv2.LINE_AA)
        if self.cursor is not None:
            rx, ry = view.to_raster(*self.cursor)
            cv2.drawMarker(pic, (int(round(rx)), int(round(ry))), (255, 64, 255), cv2.MARKER_CROSS, 4 * r, 1)
        if self.caption:
            cv2.putText(pic, self.caption, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
        return pic

    def render_line(self, y: int):
        from textual.strip import Strip
        return Strip.blank(self.size.width)        # the graphics child covers the widget

    def _changed(self) -> None:
        self._lines = None
        if self._gfx is not None:
            pic = self.picture()
            if pic is not None:
                from PIL import Image as PILImage
                self._gfx.image = PILImage.fromarray(pic)
        self.refresh()


def image_view(app, **kw) -> ImageView:
    """The app's kind of image view: graphics when enabled and supported, else half blocks."""
    gfx = getattr(app, "graphics", None)
    if gfx is None:
        return ImageView(**kw)
    widget_cls, cell_px = gfx
    return GraphicsImageView(widget_cls=widget_cls, cell_px=cell_px, **kw)


__all__ = ["GraphicsImageView", "image_view", "load_graphics"]
