"""Drive every screen of the real app against the simulated rig: record, calibrate, track, correct, re-track."""
from __future__ import annotations

import asyncio
from pathlib import Path

import numpy as np
import pytest

from labrig.store.trial import list_tracking_runs, open_trial, read_tracking_run
from labrig.tui.app import LabrigApp
from labrig.tui.screens.calibrate import CalibrateScreen
from labrig.tui.screens.record import RecordScreen
from labrig.tui.screens.review import ReviewScreen
from labrig.track.service import init_path
from labrig.tui.screens.track import TrackScreen
from labrig.tui.widgets.errors import ErrorDialog
from labrig.tui.widgets.image import ImageView

from .conftest import sim_factory, wait_for

N_FRAMES = 20


async def click_image(pilot, view: ImageView, x: float, y: float) -> None:
    col, row = view.viewport.to_cell(x, y)
    await pilot.click(view, offset=(col, row))
    await pilot.pause()


def no_error(app) -> None:
    dialogs = [s for s in app.screen_stack if isinstance(s, ErrorDialog)]
    assert not dialogs, "unexpected error dialog: " + " / ".join(d.lines[0] for d in dialogs)


async def record(pilot, app, subject="m1", trial="001") -> Path:
    await pilot.press("2")
    scr = app.screen
    assert isinstance(scr, RecordScreen)
    scr.query_one("#subject").value = subject
    scr.query_one("#trial").value = trial
    scr.query_one("#frames").value = str(N_FRAMES)
    await pilot.click("#start")
    problem = scr.query_one("#problem")
    phase = scr.query_one("#phase")
    await wait_for(pilot, lambda: ("complete" in str(phase.render()).lower() and scr._cancel is None)
                   or str(problem.render()).strip(), 90, "the trial to end")
    assert not str(problem.render()).strip(), problem.render()
    no_error(app)
    assert "complete" in str(scr.query_one("#phase").render())
    assert scr.query_one("#trial").value == "002"          # the next trial is prefilled
    return Path(app.review_trial)


def test_record_calibrate_track_correct_retrack(cfg, busy_process_pilot, monkeypatch):
    from labrig.calibrate import rig as calibrate_rig
    searches = []                     # markers searched again by the fit (the snaps' results are reused)
    find = calibrate_rig.find_markers
    monkeypatch.setattr(calibrate_rig, "find_markers", lambda *a, **k: (searches.append(1), find(*a, **k))[1])
    asyncio.run(_record_calibrate_track_correct_retrack(cfg, fit_searches=searches))


async def _record_calibrate_track_correct_retrack(cfg, size=(100, 32), shoot=None, live_preview=False,
                                                  fit_searches=None):
    """The whole session; ``shoot(app, name)`` (docs screenshots) is called on each screen."""
    app = LabrigApp(cfg, rig_factory=sim_factory(), live_preview=live_preview)
    shoot = shoot or (lambda app, name: None)
    async with app.run_test(size=size) as pilot:
        await wait_for(pilot, lambda: app.rig is not None, 30, "the rig to open")
        assert "SIMULATED RIG" in app.sub_title

        if live_preview:
            await wait_for(pilot, lambda: all(app.rig.preview.version), 30, "live previews")
            await pilot.pause(1.5)
        shoot(app, "rig")

        # ---- record -------------------------------------------------------------------
        path = await record(pilot, app)
        shoot(app, "record")
        with open_trial(path) as r:
            assert r.complete and r.n_frames == N_FRAMES
            assert not any(r.missing(c).any() for c in range(4))
        table = app.screen.query_one("#percam")
        assert table.get_cell("cam1", "received") == str(N_FRAMES)

        # ---- calibrate: load the sim images, name 7 markers by clicks, snap, fit, save ---
        await pilot.press("3")
        scr = app.screen
        assert isinstance(scr, CalibrateScreen)
        await pilot.press("o")
        await wait_for(pilot, lambda: scr.images, 30, "calibration images")
        sim = app.rig.sim
        view = scr.query_one("#calimg", ImageView)
        chosen = [0, 4, 8, 12, 16, 20, 24]
        for c in range(4):
            dets = scr.dets[scr.names[c]]
            for m in chosen:
                scr.marker = m
                x, y = sim.marker_uv[c, m]
                view.zoom_to(8.0, x, y)            # as the mouse wheel does at the marker
                await pilot.pause()
                await click_image(pilot, view, x, y)
                await pilot.press("0")
                # the click named the detected ball there if there is one, else the clicked pixel
                d = np.hypot(*(dets - (x, y)).T) if len(dets) else np.array([np.inf])
                expect = dets[np.argmin(d)] if d.min() < 4.0 else np.array([x, y])
                assert np.hypot(*(scr.seeds[c, m] - expect)) < 1.0
            assert scr.named(c) == len(chosen)
            await pilot.press("s")
            await wait_for(pilot, lambda: scr.names[c] in scr.snapped, 120, "snapping")  # 30 s ran out at load 10
            no_error(app)
            await pilot.press("right_square_bracket")
        await pilot.press("f")
        await wait_for(pilot, lambda: scr.result is not None, 60, "the fit")
        no_error(app)
        cal, fits, _ = scr.result
        assert all(f.n_markers >= len(chosen) for f in fits)
        if fit_searches is not None:
            assert not fit_searches           # every camera was snapped with these seeds: nothing found twice
        # the fitted DLT projects the object onto the true marker pixels (sim ground truth)
        from labrig.geometry.dlt import project
        reproj = project(cal.coefs, sim.lego_points)           # (M, C, 2)
        err = np.hypot(*(reproj.transpose(1, 0, 2) - sim.marker_uv).transpose(2, 0, 1))
        assert np.median(err) < 2.0, err
        assert scr.query_one("#residuals").row_count == 4
        shoot(app, "calibrate")
        await pilot.press("a")
        await wait_for(pilot, lambda: getattr(app, "saved_calibration", None), 30, "saving")
        assert (app.saved_calibration / "DLTcoefs.csv").exists()

        # ---- review (no run yet): place the initial paws by clicks, save the init file ----
        await pilot.press("5")
        scr = app.screen
        assert isinstance(scr, ReviewScreen)
        assert scr.path == path and scr.run is None
        frame_view = scr.query_one("#frame", ImageView)
        truth = sim.truth.uv[0]
        for c in range(4):
            for p in scr.side_paws():
                scr.paw = p
                await click_image(pilot, frame_view, *truth[c, p])
            await pilot.press("right_square_bracket")
        assert len(scr.init) == 8
        shoot(app, "review-init")
        await pilot.press("w")
        no_error(app)
        assert init_path(path).exists()

        # ---- track ------------------------------------------------------------------------
        await pilot.press("4")
        scr = app.screen
        assert isinstance(scr, TrackScreen)
        await wait_for(pilot, lambda: scr.paths, 20, "the trial list")
        assert scr.paths[0] == str(path)
        await pilot.press("k")                # attach the calibration accepted above
        await wait_for(pilot, lambda: "attached" in str(scr.query_one("#trackphase").render()), 20, "attaching")
        with open_trial(path) as r:
            assert r.calibration is not None
            np.testing.assert_allclose(r.calibration.coefs, cal.coefs)
        while scr.method != "slic3d":       # 'full' needs spline templates; any method exercises the UI
            await pilot.press("m")
        await pilot.press("t")
        phase = scr.query_one("#trackphase")
        await wait_for(pilot, lambda: any(w in str(phase.render()) for w in ("saved", "failed", "no initial")),
                       120, "tracking to end")
        no_error(app)
        assert list_tracking_runs(path) == ["run_001"]
        assert "collisions resolved" in str(scr.query_one("#tracksummary").render())
        trials = scr.query_one("#trials")
        await wait_for(pilot, lambda: str(trials.get_cell(str(path), "tracking")).startswith("done"), 30,
                       "the list to show the stored run")      # the list is the store's state, not a guess
        shoot(app, "track")

        # ---- review: correct a paw at frame 10, re-track forward, save as a new run ----------
        await pilot.press("v")
        scr = app.screen
        assert isinstance(scr, ReviewScreen) and scr.run is not None
        for _ in range(10):
            await pilot.press("full_stop")
        assert scr.frame == 10
        scr.cam, scr.paw = 0, 0
        scr.show()
        target = sim.truth.uv[10, 0, 0] + np.array([3.0, 0.0])
        await click_image(pilot, frame_view, *target)
        assert (10, 0, 0) in scr.corrections
        clicked = np.array(scr.corrections[(10, 0, 0)])
        await pilot.press("r")
        await wait_for(pilot, lambda: scr.unsaved, 120, "re-tracking")
        no_error(app)
        assert scr.run.xy[10, 0, 0] == pytest.approx(clicked, abs=0.01)
        assert scr.run.status[10, 0, 0] == 4           # corrected
        shoot(app, "review")
        await pilot.press("w")
        await wait_for(pilot, lambda: not scr.unsaved, 20, "saving the run")
        assert list_tracking_runs(path) == ["run_001", "run_002"]
        new = read_tracking_run(path, "run_002")
        old = read_tracking_run(path, "run_001")
        assert new.parent == "run_001"
        np.testing.assert_array_equal(new.xy[:10], old.xy[:10])   # frames before the correction kept
        await pilot.press("question_mark")
        shoot(app, "help")
