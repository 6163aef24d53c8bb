"""Rig screen: triggerbox status (firmware, rate, clock residual), cameras, a decimated live preview.

Devices are opened by labrig.acquire.service.open_live_rig in a thread
worker; the screen polls the open rig's state (acquire.service.rig_status,
which knows a recording from the live view) at display rate, and draws the
previews only when the rig's PreviewThrottle says so: the UI thread's CPU
time from one drawing to the next (conversion, rendering, compositing) is
kept under the preview's share of a core (smaller while a trial records). A device
that cannot be opened or goes away shows as such, with the error in a
dialog.
"""
from __future__ import annotations

import time

from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Grid
from textual.widgets import DataTable, Static

from labrig.acquire import service as acquisition
from labrig.doctor.report import run_doctor
from labrig.tui.screens.base import AreaScreen
from labrig.tui.widgets.graphics import image_view
from labrig.tui.widgets.image import ImageView

def box_status(box) -> str:
    """One line describing the triggerbox alone (no rig open)."""
    return acquisition.rig_status(None)["box"] if box is None else "triggerbox: open"


class RigScreen(AreaScreen):
    AREA = "Rig"
    BINDINGS = [Binding("c", "connect", "Connect"), Binding("x", "disconnect", "Disconnect"),
                Binding("l", "live", "Live view"), Binding("d", "doctor", "Doctor", show=False)]
    DEFAULT_CSS = """
    RigScreen #box { height: 2; padding: 0 1; }
    RigScreen #cams { height: 6; }
    RigScreen #previews { grid-size: 2 2; grid-gutter: 0 1; height: 1fr; }
    RigScreen #doctor { height: 12; display: none; }
    RigScreen #doctor.shown { display: block; }
    """

    def body(self) -> ComposeResult:
        yield Static(box_status(None), id="box")
        yield DataTable(id="cams", cursor_type="row", zebra_stripes=True)
        yield Static("", id="cam-missing", classes="missing")
        yield DataTable(id="doctor", cursor_type="row", zebra_stripes=True)
        with Grid(id="previews"):
            for c in self.app.config.cameras:
                yield image_view(self.app, id=f"preview-{c.name}")

    def on_mount(self) -> None:
        table = self.query_one("#cams", DataTable)
        for col in ("camera", "side", "backend", "serial", "state", "size", "preview",):
            table.add_column(col, key=col)
        for c in self.app.config.cameras:
            table.add_row(c.name, c.side, c.backend, c.serial or "-", "closed", "", "", key=c.name)
            self.query_one(f"#preview-{c.name}", ImageView).caption = f"{c.name}: no preview"
        self._preview_version: dict[str, int] = {}
        self._cpu_at_draw: float | None = None
        self.refresh_status()
        self.set_interval(0.5, self.refresh_status)
        if self.app.autoconnect and self.app.rig is None:
            self.action_connect()

    # ---- connecting ------------------------------------------------------------
    def action_connect(self) -> None:
        self.query_one("#box", Static).update("triggerbox: connecting ...")
        self.connect_worker()

    @work(thread=True, exclusive=True, group="rig", exit_on_error=False)
    def connect_worker(self) -> None:
        app = self.app
        app.call_from_thread(app.close_rig)
        try:
            handle = acquisition.open_live_rig(app.config, app.rig_factory)
        except Exception as exc:        # device errors and anything else: a dialog, never a traceback
            self.fail(exc, "connecting to the rig")
            app.call_from_thread(self.refresh_status)
            return
        app.call_from_thread(setattr, app, "rig", handle)
        app.call_from_thread(self.refresh_status)
        if app.live_preview:
            app.call_from_thread(app.toggle_live, True)

    # ---- doctor (d): the checks of `labrig doctor`, with their fixes ---------------------
    def action_doctor(self) -> None:
        table = self.query_one("#doctor", DataTable)
        table.add_class("shown")
        table.clear(columns=True)
        for col in ("check", "status", "detail / fix"):
            table.add_column(col, key=col)
        if self.app.rig is not None:
            table.add_row("doctor", "-", "disconnect the rig first (x): the doctor opens the devices itself")
            return
        table.add_row("doctor", "...", "running the checks")
        self.doctor_worker()

    @work(thread=True, exclusive=True, group="doctor", exit_on_error=False)
    def doctor_worker(self) -> None:
        try:
            checks = run_doctor(self.app.config, write_mb=64)
        except Exception as exc:
            self.fail(exc, "running the doctor")
            return
        self.app.call_from_thread(self.show_doctor, checks)

    def show_doctor(self, checks) -> None:
        table = self.query_one("#doctor", DataTable)
        table.clear()
        colour = {"ok": "green", "warn": "yellow", "fail": "b red", "skip": "dim"}
        for c in checks:
            text = c.detail + (f"  → fix: {c.fix}" if c.fix and c.status in ("warn", "fail") else "")
            table.add_row(c.name, f"[{colour[c.status]}]{c.status.upper()}[/]", text)

    def action_live(self) -> None:
        """Start or stop the idle live preview (software triggers at display rate)."""
        self.app.toggle_live()

    def action_disconnect(self) -> None:
        self.app.close_rig()
        self.refresh_status()

    # ---- display -------------------------------------------------------------------
    def refresh_status(self) -> None:
        rig = self.app.rig
        status = acquisition.rig_status(rig)
        self.query_one("#box", Static).update(status["box"])
        table = self.query_one("#cams", DataTable)
        cams = {c.name: c for c in getattr(rig, "cameras", []) or []}
        preview = getattr(rig, "preview", None)
        throttle = getattr(rig, "throttle", None)
        draw = throttle is None or throttle.due()
        cpu = time.thread_time()        # the UI thread's CPU since the last drawing: drawing, rendering, all
        for i, cfg in enumerate(self.app.config.cameras):
            cam = cams.get(cfg.name)
            state = "closed" if cam is None else status["cameras"].get(cfg.name, "open")
            size = "" if cam is None else f"{cam.width}x{cam.height}"
            table.update_cell(cfg.name, "state", state, update_width=True)
            table.update_cell(cfg.name, "size", size, update_width=True)
            view = self.query_one(f"#preview-{cfg.name}", ImageView)
            version = preview.version[i] if preview is not None else 0
            if not version:
                view.caption = f"{cfg.name}: {'no preview yet' if cam is not None else state}"
                view.refresh()
                continue
            if draw and self._preview_version.get(cfg.name) != version:
                self._preview_version[cfg.name] = version
                latest = preview.latest_rgb(i, max_width=256)
                if latest is not None:
                    img, pulse = latest
                    view.caption = f"{cfg.name} " + (f"pulse {pulse}" if pulse >= 0 else "live")
                    view.set_image(img)
                    table.update_cell(cfg.name, "preview", f"{preview.taken[i]} frames", update_width=True)
        if draw and throttle is not None and preview is not None and any(preview.version):
            if self._cpu_at_draw is not None:
                throttle.spent(cpu - self._cpu_at_draw)
            self._cpu_at_draw = cpu
