"""Start ``labrig tui`` in a real terminal (tmux, 80x24), send keys, read the screen back."""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import time
import uuid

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
