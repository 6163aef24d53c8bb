"""The use cases behind the TUI: run summaries, frames to look at, the trial report, the preview budget."""
from __future__ import annotations

import numpy as np

from labrig.acquire.live import PreviewThrottle
from labrig.acquire.service import rig_status, trial_report
from labrig.store.tracks import STATUS, TrackingRun
from labrig.track.service import frames_to_review, summarize
from labrig.tui.widgets.eta import eta_text

from .conftest import SIDES, make_trial


def _run(n=100):
    run = TrackingRun.empty(n, 4)
    own = [[0, 1], [0, 1], [2, 3], [2, 3]]
    for c, paws in enumerate(own):
        run.status[:, c, paws] = STATUS["detected"]
        run.score[:, c, paws] = 0.2
        run.xy[:, c, paws] = 100.0
    return run


def test_a_cancelled_run_does_not_count_the_frames_it_never_reached_as_lost():
    run = _run()
    run.status[50:] = STATUS["lost"]                 # what the tracker leaves after a cancel at frame 50
    run.params = {"frames_tracked": [0, 50], "first_frame": 0}
    run.note = "cancelled at frame 50"
    s = summarize(run, SIDES)
    assert s.frames_with["lost"] == 0 and s.n_tracked == 50
    assert "50 of 100 frames tracked" in s.line()
    assert any("frames 50-99 were not tracked" in w for w in s.warnings)


def test_a_mostly_remapped_run_is_not_summarised_as_fine():
    run = _run()
    run.status[:92, 0, 0] = STATUS["remapped"]
    s = summarize(run, SIDES)
    assert s.frames_with["remapped"] == 92 and s.frames_with["lost"] == 0
    assert any("92 of 100 frames (92%) have a remapped paw" in w for w in s.warnings)
    assert s.to_review >= 92


def test_frames_to_review_finds_lost_remapped_predicted_low_scores_and_jumps():
    run = _run(40)
    run.status[3, 0, 0] = STATUS["remapped"]
    run.status[7, 0, 1] = STATUS["predicted"]
    run.status[11, 0, 0] = STATUS["lost"]
    run.score[15, 0, 1] = 9.0                         # the worst score of the run
    run.xy[20:, 0, 0] += 80.0                         # a jump of 80 px at frame 20
    run.status[25, 2, 2] = STATUS["lost"]             # another camera: not this one's
    got = frames_to_review(run, 0, [0, 1])
    assert list(got) == [3, 7, 11, 15, 20]
    assert list(frames_to_review(run, 2, [2, 3])) == [25]


def test_trial_report_of_a_cancelled_trial_reads_back_what_was_captured(tmp_path):
    path = make_trial(tmp_path, n=10, got=4, reason="cancelled by the user", emitted=4)
    rep = trial_report(path)
    text = rep.format()
    assert not rep.complete and "cancelled by the user" in text
    assert "emitted 4 of 10 pulses" in text and "4 of 10 frames in every camera" in text
    assert all(c.received == 4 and c.missing_pulses == list(range(4, 10)) for c in rep.cameras)
    assert np.isclose(rep.cameras[0].achieved_rate_hz, 250.0)
    assert np.isclose(rep.captured_s, 4 / 250.0)       # the real duration, not the asked-for one
    assert "10 emitted of 10" not in text


def test_preview_throttle_keeps_drawing_under_its_share():
    now = [0.0]
    th = PreviewThrottle(share=0.1, min_interval=0.5, clock=lambda: now[0])
    assert th.due()
    th.spent(0.02)                                    # cheap: the display rate limits
    assert th.interval == 0.5
    for _ in range(5):
        th.spent(0.2)                                 # 0.2 s a drawing at 10% -> every 2 s at least
    assert th.interval > 1.9 and not th.due()
    th.set_share(0.03)                                # a recording starts
    assert th.interval > 6.0


def test_rig_status_says_recording_not_armed_and_no_clock_residual():
    class Box:
        connected, emulator, version, running, port = True, object(), 14, True, None
        rate_hz = 250.0

        class clock:
            fit = {"valid": True, "residual_rms": 1.651951, "n_used": 3}

    class Cam:
        name, state = "cam1", "armed"

    class Live:
        box, cameras, live = Box(), [Cam()], False

        class recording:
            @staticmethod
            def is_set():
                return True
    st = rig_status(Live())
    assert "recording" in st["box"] and "1651951" not in st["box"]
    assert st["cameras"] == {"cam1": "recording"}


def test_eta_says_elapsed_and_remaining():
    assert eta_text(2.0, 0, 100) == "2.0 s elapsed"
    assert eta_text(10.0, 50, 100) == "10.0 s elapsed, ~10.0 s left"
    assert eta_text(100.0, 10, 100) == "1 min 40 s elapsed, ~15 min 00 s left"
