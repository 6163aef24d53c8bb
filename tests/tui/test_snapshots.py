"""Snapshot tests: the layout of every screen at 80x24 (pytest-textual-snapshot; SVGs in __snapshots__).

Update after an intended change with ``pytest tests/tui --snapshot-update`` and look at the SVGs.
"""
from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from labrig.calibrate.io import write_object_csv
from labrig.trial import write_tracking_run
from labrig.tui.app import LabrigApp

from .conftest import sim_factory, small_config, truth_run, write_sim_trial

N = 6
TODAY = lambda: dt.date(2026, 1, 2)   # noqa: E731  the session field's default


@pytest.fixture(scope="module")
def sim():
    from labrig.sim.rig import SimRig
    return SimRig(seed=0, n_frames=N, width=512, height=176)


@pytest.fixture
def store(tmp_path, sim):
    """A data dir with one simulated trial carrying the ground truth as its tracking run."""
    data = tmp_path / "data"
    path = write_sim_trial(data / "m1" / "2026-01-02" / "simrig-001.h5", sim, N, calibration=sim.calibration)
    write_tracking_run(path, truth_run(sim, N))
    return data, path


def make_app(data, **kw):
    return LabrigApp(small_config(data), autoconnect=False, live_preview=False, today=TODAY, **kw)


async def settle(pilot):
    await pilot.app.workers.wait_for_complete()
    await pilot.pause()


def test_rig_disconnected(snap_compare, tmp_path):
    assert snap_compare(make_app(tmp_path), run_before=settle)


def test_record_form(snap_compare, tmp_path):
    async def before(pilot):
        await pilot.press("2")
        await settle(pilot)
    assert snap_compare(make_app(tmp_path), run_before=before)


def test_record_invalid_subject(snap_compare, tmp_path):
    async def before(pilot):
        await pilot.press("2")
        pilot.app.screen.query_one("#subject").value = "../etc"
        await pilot.press("ctrl+r")
        await settle(pilot)
    assert snap_compare(make_app(tmp_path), run_before=before)


def test_calibrate_with_marks(snap_compare, tmp_path, sim):
    import cv2
    folder = tmp_path / "calimages"
    folder.mkdir()
    for c, name in enumerate(sim.camera_names):
        cv2.imwrite(str(folder / f"{name}.png"), sim.render_calibration(c))
    write_object_csv(folder / "lego_object.csv", sim.lego_points)

    async def before(pilot):
        await pilot.press("3")
        scr = pilot.app.screen
        scr.query_one("#caldir").value = str(folder)
        await pilot.press("o")
        await settle(pilot)
        view = scr.query_one("#calimg")
        for m in (0, 4, 8):
            scr.marker = m
            col, row = view.viewport.to_cell(*sim.marker_uv[0, m])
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
    assert snap_compare(app, run_before=settle)
