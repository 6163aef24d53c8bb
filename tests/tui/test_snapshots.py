"""Snapshot tests: the layout of every screen at 80x24 (pytest-textual-snapshot; SVGs in __snapshots__).

Update after an intended change with ``pytest tests/tui --snapshot-update`` and look at the SVGs.
"""
from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from labrig.calibrate.io import write_object_csv
from labrig.store.trial import write_tracking_run
from labrig.tui.app import LabrigApp

from .conftest import H, W, small_config

N = 6
TODAY = lambda: dt.date(2026, 1, 2)   # noqa: E731  the session field's default
SIDES = ["right", "right", "left", "left"]

# The snapshots hold layouts, so their images are made here (not by the simulator, whose rendering
# may improve without the UI changing): a gradient with a bright "paw" blob per side paw.


def paw_xy(f: int, c: int, p: int) -> tuple[float, float]:
    return 120.0 + 90 * (p % 2) + 8 * f + 10 * c, 110.0 - 12 * (p % 2) + 3 * f


def frame(c: int, f: int) -> np.ndarray:
    yy, xx = np.mgrid[0:H, 0:W]
    img = np.stack([(xx * 255 // W), (yy * 255 // H), np.full_like(xx, 60 + 40 * c)], axis=2).astype(np.uint8)
    for p in range(4):
        x, y = paw_xy(f, c, p)
        img[(xx - x) ** 2 + (yy - y) ** 2 < 36] = (250, 120, 160)
    return img


def balls_image(c: int) -> np.ndarray:
    img = np.full((H, W, 3), (40, 90, 40), np.uint8)
    yy, xx = np.mgrid[0:H, 0:W]
    for x, y in BALLS_UV[c]:
        img[(xx - x) ** 2 + (yy - y) ** 2 < 16] = 255
    return img


OBJECT = np.array([[x, y, z] for x in (0, 40, 80, 120, 160) for y, z in ((0, 0), (30, 10), (0, 20), (30, 30), (15, 40))],
                  float)
BALLS_UV = [np.array([[60 + 1.9 * X + 0.4 * Y + 8 * c, 140 - 0.5 * Y - 1.8 * Z] for X, Y, Z in OBJECT])
            for c in range(4)]


@pytest.fixture
def store(tmp_path):
    """A data dir with one trial of synthetic frames and one tracking run (detected and remapped paws)."""
    from labrig.conventions import PAWS, paw_side
    from labrig.store.tracks import STATUS, TrackingRun
    from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter
    data = tmp_path / "data"
    cams = [CameraSpec(f"cam{c + 1}", W, H, None, SIDES[c]) for c in range(4)]
    meta = TrialMeta("m1", "2026-01-02", "001", "simrig", start_time="2026-01-02T10:00:00+00:00")
    w = TrialWriter.create(data / "m1" / "2026-01-02" / "simrig-001.h5", cameras=cams, n_frames=N,
                           rate_hz=250.0, meta=meta, check_disk=False)
    for f in range(N):
        for c in range(4):
            w.write_frame(c, f, rgb=frame(c, f), counter=f + 1, cam_timestamp=f / 250, host_time=f / 250, pulse=f)
    path = w.close()
    run = TrackingRun.empty(N, 4, camera_names=[c.name for c in cams], method="full",
                            created="2026-01-02T10:00:00+00:00")
    for f in range(N):
        for c in range(4):
            for p, paw in enumerate(PAWS):
                if paw_side(paw) == SIDES[c]:
                    run.xy[f, c, p] = paw_xy(f, c, p)
                    run.status[f, c, p] = STATUS["remapped" if (f + p) % 3 == 0 else "detected"]
                    run.score[f, c, p] = 0.2
    write_tracking_run(path, run)
    return data, path


def make_app(data, **kw):
    return LabrigApp(small_config(data), autoconnect=False, live_preview=False, today=TODAY, **kw)


async def settle(pilot):
    # A finished worker can post a message that starts another (the trial list
    # highlights a row, which loads that trial's summary): settle until no worker
    # is left running, so the snapshot never races the second one.
    for _ in range(10):
        await pilot.app.workers.wait_for_complete()
        await pilot.pause()
        await pilot.wait_for_scheduled_animations()
        await pilot.pause()
        if not any(w.is_running for w in pilot.app.workers):
            break


def test_rig_disconnected(snap_compare, tmp_path):
    assert snap_compare(make_app(tmp_path), run_before=settle)


def test_record_form(snap_compare, tmp_path):
    async def before(pilot):
        await pilot.press("2")
        pilot.app.screen.query_one("#subject").cursor_blink = False   # focus is in the subject: a steady cursor
        await settle(pilot)
    assert snap_compare(make_app(tmp_path), run_before=before)


def test_record_invalid_subject(snap_compare, tmp_path):
    async def before(pilot):
        await pilot.press("2")
        pilot.app.screen.query_one("#subject").value = "../etc"
        await pilot.press("ctrl+r")
        await pilot.press("escape")          # leave the field: no blinking cursor in the snapshot
        await settle(pilot)
    assert snap_compare(make_app(tmp_path), run_before=before)


def test_calibrate_with_marks(snap_compare, tmp_path, monkeypatch):
    import cv2
    monkeypatch.chdir(tmp_path)
    folder = tmp_path / "calimages"
    folder.mkdir()
    for c in range(4):
        cv2.imwrite(str(folder / f"cam{c + 1}.png"), balls_image(c)[:, :, ::-1])
    write_object_csv(folder / "lego_object.csv", OBJECT)

    async def before(pilot):
        await pilot.press("3")
        scr = pilot.app.screen
        scr.query_one("#caldir").value = "calimages"
        await pilot.press("o")
        await settle(pilot)
        view = scr.query_one("#calimg")
        for m in (0, 4, 8):
            scr.marker = m
            col, row = view.viewport.to_cell(*BALLS_UV[0][m])
            await pilot.click(view, offset=(col, row))
        await settle(pilot)
    assert snap_compare(make_app(tmp_path), run_before=before)


def test_track_list(snap_compare, store):
    data, _ = store

    async def before(pilot):
        await pilot.press("4")
        await settle(pilot)
    assert snap_compare(make_app(data), run_before=before)


def test_review_overlay(snap_compare, store):
    data, path = store
    app = make_app(data)
    app.review_trial = path

    async def before(pilot):
        await pilot.press("5")
        await settle(pilot)
        for _ in range(3):
            await pilot.press("full_stop")
        await pilot.press("right_square_bracket")
        await settle(pilot)
    assert snap_compare(app, run_before=before)


def test_help(snap_compare, tmp_path):
    assert snap_compare(make_app(tmp_path), press=["question_mark"], run_before=settle)


def test_device_error_dialog(snap_compare, tmp_path):
    """A triggerbox that is not there: a dialog with the error and its cause, never a traceback."""
    cfg = small_config(tmp_path)
    cfg.triggerbox.port = "/dev/labrig-no-such-port"
    app = LabrigApp(cfg, autoconnect=True, live_preview=False, today=TODAY)

    async def before(pilot):
        from labrig.tui.widgets.errors import ErrorDialog
        await settle(pilot)
        for _ in range(100):
            if isinstance(pilot.app.screen, ErrorDialog) and pilot.app.screen.query("#ok"):
                break
            await pilot.pause(0.05)
        assert isinstance(pilot.app.screen, ErrorDialog)
        await settle(pilot)
    assert snap_compare(app, run_before=before)
