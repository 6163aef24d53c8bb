"""The image widget and its maths, the error dialog's cause chain, the record form's parsing."""
from __future__ import annotations

import asyncio

import numpy as np
import pytest
from rich.color import Color
from textual.app import App

from labrig.errors import ConfigError, DeviceError, DeviceTimeoutError
from labrig.tui.screens.record import next_trial, parse_frames
from labrig.tui.widgets.errors import cause_chain, error_title
from labrig.tui.widgets.image import ImageView, Marker
from labrig.tui.widgets.raster import Viewport, render_raster


def test_viewport_fit_and_cells():
    v = Viewport(2048, 700, 80, 20)
    assert v.fit_scale == pytest.approx(80 / 2048)          # width limits: 2*20/700 is larger
    assert v.zoom == 1.0 and (v.cx, v.cy) == (1024, 350)
    # 700 px at 80/2048 raster px per px = 27.3 of 40 raster rows, centred: starts at raster row 6.3 = cell 3
    assert v.to_cell(0, 0) == (0, 3)
    col, row = v.to_cell(2047, 699)
    assert col == 79
    x, y = v.from_cell(*v.to_cell(1000, 300))
    assert abs(x - 1000) <= 1 / v.scale and abs(y - 300) <= 2 / v.scale


def test_viewport_zoom_clamps_and_pans_inside_the_image():
    v = Viewport(2048, 700, 80, 20).zoomed(1e6, 0, 0)
    assert v.scale == pytest.approx(8.0)                     # at most 8 raster pixels per image pixel
    ox, oy = v.origin
    assert ox == pytest.approx(0) and oy == pytest.approx(0)   # centre clamped so the view stays inside
    assert Viewport(2048, 700, 80, 20).zoomed(0.01).zoom == 1.0
    with pytest.raises(ValueError):
        Viewport(0, 10, 5, 5)


def test_render_raster_area_average_and_full_resolution():
    img = np.zeros((4, 8, 3), np.uint8)
    img[:, ::2] = 200                                         # columns alternate 200, 0
    ras = render_raster(img, Viewport(8, 4, 4, 1))           # 8 -> 4 columns: every pair averages to 100
    assert ras.shape == (2, 4, 3)
    assert np.all(ras == 100)
    v = Viewport(8, 4, 4, 1).zoomed(100, 0.5, 0.5)           # zoomed in: nearest neighbour, no blur
    ras = render_raster(img, v)
    assert set(np.unique(ras)) <= {0, 200}


def test_cause_chain_and_title():
    try:
        try:
            raise OSError("[Errno 5] Input/output error: '/dev/ttyACM0'")
        except OSError as exc:
            raise DeviceTimeoutError("triggerbox did not answer V?") from exc
    except DeviceError as err:
        lines = cause_chain(err)
    assert lines == ["DeviceTimeoutError: triggerbox did not answer V?",
                     "OSError: [Errno 5] Input/output error: '/dev/ttyACM0'"]
    assert error_title(DeviceTimeoutError("x"), "recording") == "Device error while recording"
    assert error_title(ValueError("x")).startswith("Internal error")


def test_parse_frames_and_next_trial():
    assert parse_frames("1000", 250) == 1000
    assert parse_frames("4s", 250) == 1000
    assert parse_frames("0.5 s", 250) == 125
    for bad in ("", "-3", "0", "4 min", "1e3"):
        with pytest.raises(ConfigError):
            parse_frames(bad, 250)
    assert next_trial("001") == "002" and next_trial("t9") == "t10" and next_trial("a") == "a-2"
    assert next_trial("099") == "100"


class _One(App):
    def __init__(self, view):
        super().__init__()
        self.view = view
        self.got = []

    def compose(self):
        yield self.view

    def on_image_view_clicked(self, message: ImageView.Clicked) -> None:
        self.got.append((message.x, message.y))


def test_image_view_half_blocks_markers_and_click():
    """Each cell is '▀' with fg = upper pixel and bg = lower pixel; markers filled/hollow; clicks map back."""
    img = np.zeros((40, 40, 3), np.uint8)
    img[0::2] = (255, 0, 0)                                   # even rows red, odd rows blue
    img[1::2] = (0, 0, 255)
    view = ImageView(img)

    async def run():
        app = _One(view)
        got = app.got
        async with app.run_test(size=(40, 20)) as pilot:
            await pilot.pause()
            assert view.viewport.scale == pytest.approx(1.0)   # 40 px in 40 columns, 40 rows in 20 cells
            seg = list(view.render_line(5))[3]
            assert seg.text == "▀"
            assert seg.style.color == Color.from_rgb(255, 0, 0)
            assert seg.style.bgcolor == Color.from_rgb(0, 0, 255)
            view.set_markers([Marker(10, 10, (0, 255, 0), True, "A"), Marker(20, 30, (0, 255, 0), False)])
            await pilot.pause()
            line = "".join(s.text for s in view.render_line(5))
            assert line[10:12] == "●A"
            assert "".join(s.text for s in view.render_line(15))[20] == "○"
            await pilot.click(view, offset=(7, 9))
            await pilot.pause()
            assert got and got[0] == pytest.approx((7, 18.5), abs=0.01)
            assert "".join(s.text for s in view.render_line(9))[7] == "╋"
            await pilot.press("plus")
            assert view.viewport.zoom == 2.0
    asyncio.run(run())


def test_run_summary_counts_each_cameras_own_paws():
    from labrig.store.tracks import STATUS, TrackingRun
    from labrig.tui.screens.track import run_summary
    run = TrackingRun.empty(5, 4)                    # all 'lost', also the other side's (untracked) cells
    own = [[0, 1], [0, 1], [2, 3], [2, 3]]
    for c, paws in enumerate(own):
        run.status[:, c, paws] = STATUS["detected"]
    run.status[2, 0, 1] = STATUS["predicted"]
    run.status[3, 2, 2] = STATUS["remapped"]
    run.status[4, 3, 3] = STATUS["lost"]
    run.status[1:3, 1, 0] = STATUS["interpolated"]
    run.events = [{"frame": 1, "camera": "cam1", "kind": "collision_II_end"}, {"frame": 1, "kind": "swap"}]
    text = run_summary(run, ["right", "right", "left", "left"])
    assert "collisions resolved 2" in text
    assert "predicted 1, interpolated 2, remapped 1, lost 1" in text


@pytest.mark.parametrize("kind", ["TGPImage", "SixelImage"])
def test_graphics_view_pixels_markers_and_clicks(kind):
    """--graphics: the visible frame at terminal-pixel resolution, markers drawn in, clicks at true aspect."""
    import textual_image.widget as tw   # installed by the test extra: missing = failure
    from labrig.tui.widgets.graphics import GraphicsImageView
    img = np.zeros((80, 160, 3), np.uint8)
    img[:, 80:] = (0, 200, 0)                                 # right half green
    view = GraphicsImageView(img, widget_cls=getattr(tw, kind), cell_px=(8, 16))
    app = _One(view)

    async def run():
        async with app.run_test(size=(20, 10)) as pilot:        # 160 x 160 terminal pixels
            await pilot.pause()
            assert view.viewport.scale == pytest.approx(1.0)    # 160 px wide in 20 cells of 8 px
            pic = view.picture()
            assert pic.shape == (160, 160, 3)
            assert tuple(pic[60, 40]) == (0, 0, 0) and tuple(pic[60, 120]) == (0, 200, 0)
            view.set_markers([Marker(40, 40, (255, 0, 0), True)])
            rx, ry = view.viewport.to_raster(40, 40)
            assert tuple(view.picture()[int(ry), int(rx)]) == (255, 0, 0)
            await pilot.click(view, offset=(5, 3))                # cell (5, 3) = pixels (44, 56) of the terminal
            await pilot.pause()
            x, y = app.got[0]
            assert (x, y) == pytest.approx(view.viewport.from_raster(44, 56))
            assert view._gfx.image is not None                  # handed to textual-image
    asyncio.run(run())
