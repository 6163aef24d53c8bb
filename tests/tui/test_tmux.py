"""Start ``labrig tui`` in a real terminal (tmux, 80x24), send keys, read the screen back."""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import time
import uuid

import numpy as np
import pytest

from tests.conftest import need_tools


def _tmux(sock: str, *args: str) -> str:
    return subprocess.run(["tmux", "-L", sock, *args], check=True, capture_output=True, text=True,
                          timeout=10).stdout


def _wait_screen(sock: str, *texts: str, timeout: float = 30.0) -> str:
    """Wait until every one of ``texts`` is on the screen at once.

    Textual paints a screen in several passes (the header can be on screen before the table
    below it), so waiting for one string and then asserting another races the renderer.
    """
    t0 = time.monotonic()
    screen = ""
    while time.monotonic() - t0 < timeout:
        screen = _tmux(sock, "capture-pane", "-p", "-t", "labrig")
        if all(text in screen for text in texts):
            return screen
        time.sleep(0.2)
    missing = [text for text in texts if text not in screen]
    raise AssertionError(f"{missing!r} did not appear within {timeout:.0f} s; the screen was:\n{screen}")


def test_labrig_tui_in_tmux_80x24(tmp_path):
    need_tools("tmux")
    exe = shutil.which("labrig")
    cmd = [exe] if exe else [sys.executable, "-m", "labrig.cli"]
    cmd += ["tui", "--data-dir", str(tmp_path / "data"), "--no-connect"]
    sock = f"labrig-test-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    env_cmd = "env COLORTERM=truecolor " + shlex.join(cmd)
    try:
        _tmux(sock, "new-session", "-d", "-x", "80", "-y", "24", "-s", "labrig", env_cmd)
        # the rig screen, its status line, camera table and footer of bindings, all painted
        screen = _wait_screen(sock, "SIMULATED RIG", "triggerbox: not connected", "cam4",
                              "Screens", "Help")
        lines = screen.splitlines()
        assert len(lines) <= 24 and all(len(line) <= 80 for line in lines)
        _tmux(sock, "send-keys", "-t", "labrig", "2")
        _wait_screen(sock, "Record · SIMULATED RIG")
        # wait for the form itself: a notification toast can cover it for a few seconds
        _wait_screen(sock, "4.00 s at 250 Hz", "frames")
        _tmux(sock, "send-keys", "-t", "labrig", "m", "7")       # typing goes into the subject field
        _wait_screen(sock, "subject  m7")
        _tmux(sock, "send-keys", "-t", "labrig", "F1")          # help, also from inside a field
        _wait_screen(sock, "labrig terminal UI")
        _tmux(sock, "send-keys", "-t", "labrig", "Escape")
        time.sleep(0.5)          # a lone ESC: keys sent right after it would read as alt+key
        _wait_screen(sock, "Record · SIMULATED RIG")
        _tmux(sock, "send-keys", "-t", "labrig", "Escape")   # leave the subject field, where typing goes
        time.sleep(0.5)
        _tmux(sock, "send-keys", "-t", "labrig", "4")
        _wait_screen(sock, "no trials in")
        _tmux(sock, "send-keys", "-t", "labrig", "C-q")
        t0 = time.monotonic()
        while time.monotonic() - t0 < 15:
            alive = subprocess.run(["tmux", "-L", sock, "has-session", "-t", "labrig"],
                                   capture_output=True).returncode == 0
            if not alive:
                break
            time.sleep(0.2)
        assert not alive, "labrig tui did not quit on ctrl+q"
    finally:
        subprocess.run(["tmux", "-L", sock, "kill-server"], capture_output=True)


@pytest.mark.parametrize("size", [(80, 24), (120, 40)])
def test_tmux_track_and_review_show_what_matters(tmp_path, size):
    """In a real terminal: an incomplete trial's problem and both rigs' names on Track; Review's footer
    keeps Save and Help; n reports the frames to look at."""
    need_tools("tmux")
    from tests.tui.conftest import make_trial
    from labrig.store.tracks import STATUS

    def remap(run):
        run.status[2, :, :] = np.where(run.status[2] == STATUS["detected"], STATUS["remapped"], run.status[2])
    data = tmp_path / "data"
    make_trial(data, "001", n=6, got=2, reason="cancelled by the user", rig="rig1")
    make_trial(data, "001", n=6, rig="simrig", subject="m2", run=remap)
    exe = shutil.which("labrig")
    cmd = [exe] if exe else [sys.executable, "-m", "labrig.cli"]
    cmd += ["tui", "--data-dir", str(data), "--no-connect"]
    sock = f"labrig-test-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    w, h = size
    try:
        _tmux(sock, "new-session", "-d", "-x", str(w), "-y", str(h), "-s", "labrig",
              f"env COLORTERM=truecolor XDG_STATE_HOME={shlex.quote(str(tmp_path))} " + shlex.join(cmd))
        _wait_screen(sock, "SIMULATED RIG", "Help", timeout=120)
        _tmux(sock, "send-keys", "-t", "labrig", "4")
        screen = _wait_screen(sock, "rig1-001", "simrig-001", "incomplete", "? Help", "e Export")
        assert all(len(line) <= w for line in screen.splitlines())
        _tmux(sock, "send-keys", "-t", "labrig", "/")           # filter to the tracked trial
        _wait_screen(sock, "▏^p palette")
        time.sleep(1.0)                                          # the filter field takes the focus
        _tmux(sock, "send-keys", "-t", "labrig", "m", "2")
        _wait_screen(sock, "simrig-001", "m2")
        _tmux(sock, "send-keys", "-t", "labrig", "Enter")
        _wait_screen(sock, "to look at")
        _tmux(sock, "send-keys", "-t", "labrig", "v")
        _wait_screen(sock, "Review · SIMULATED RIG", "w Save", "? Help", "r Re-track")
        _tmux(sock, "send-keys", "-t", "labrig", "n")
        _wait_screen(sock, "frame 2: 1 of 1 to look at")
        _tmux(sock, "send-keys", "-t", "labrig", "C-q")
    finally:
        subprocess.run(["tmux", "-L", sock, "kill-server"], capture_output=True)
