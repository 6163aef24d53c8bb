"""CLI habits: the exit-code table, terminal-aware progress, -q / -v / --log-file on every command."""
from __future__ import annotations

import io
import logging
import subprocess
import sys

import pytest

from labrig.cli import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_USAGE, build_parser, exit_code, main
from labrig.errors import CalibrationError, ConfigError, DeviceTimeoutError, TrialFileError
from labrig.progress import PhasedProgress, Progress


def test_exit_code_table():
    assert exit_code(TrialFileError("x")) == EXIT_ERROR == 1
    assert exit_code(DeviceTimeoutError("x")) == 1 and exit_code(CalibrationError("x")) == 1
    assert exit_code(ConfigError("x")) == EXIT_USAGE == 2
    assert exit_code(KeyboardInterrupt()) == EXIT_INTERRUPTED == 130


def test_exit_codes_through_the_cli(tmp_path, capsys):
    assert main(["info", str(tmp_path / "nope.h5")]) == 1            # data error (was 2)
    assert main(["config", "check", str(tmp_path / "nope.toml")]) == 2
    with pytest.raises(SystemExit) as e:
        main(["export"])                                               # argparse usage error
    assert e.value.code == 2
    assert main([]) == 2                                               # no command: usage


def test_unexpected_errors_exit_1_with_the_traceback_logged(tmp_path, monkeypatch, capsys):
    import labrig.commands as cmds
    monkeypatch.setattr(cmds, "_info", lambda args: 1 / 0)
    log = tmp_path / "night.log"
    assert main(["info", "x.h5", "--log-file", str(log)]) == 1
    assert "ZeroDivisionError" in capsys.readouterr().err
    assert "ZeroDivisionError" in log.read_text()


def test_interrupt_exits_130(monkeypatch, capsys):
    import labrig.commands as cmds

    def stop(args):
        raise KeyboardInterrupt
    monkeypatch.setattr(cmds, "_info", stop)
    assert main(["info", "x.h5"]) == 130
    assert "interrupted" in capsys.readouterr().err


def test_every_command_takes_q_v_and_log_file():
    parser = build_parser()
    from labrig.cli import _all_subparsers
    subs = list(_all_subparsers(parser))
    assert len(subs) > 15
    for sp in subs:
        opts = sp._option_string_actions
        assert {"-q", "-v", "--log-file"} <= set(opts), sp.prog
    a = parser.parse_args(["track", "t.h5", "-vv", "--log-file", "x.log"])
    assert a.verbose == 2 and a.log_file == "x.log" and not a.quiet
    assert parser.parse_args(["-v", "track", "t.h5"]).verbose == 1
    assert parser.parse_args(["-q", "sim", "-o", "x"]).quiet and parser.parse_args(["sim", "-o", "x", "-q"]).quiet


def test_progress_is_plain_lines_when_not_a_terminal():
    s = io.StringIO()
    bar = Progress("tracking", stream=s, tty=False)
    for k in range(1, 1001):
        bar(k, 1000)
    text = s.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert 10 <= len(lines) <= 12                                  # every 10 %, not 1000 updates
    assert lines[-1].startswith("tracking: 1000/1000 (100%)")


def test_progress_redraws_in_place_on_a_terminal():
    s = io.StringIO()
    t = [0.0]
    bar = Progress("video", stream=s, tty=True, clock=lambda: t[0])
    for k in range(1, 101):
        t[0] += 0.01
        bar(k, 100)
    text = s.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")           # one line, finished
    assert 5 <= text.count("\r") <= 12                             # throttled to every 0.2 s
    assert "100/100" in text
    q = io.StringIO()
    quiet = Progress("x", stream=q, enabled=False)
    quiet(1, 2)
    quiet(2, 2)
    assert q.getvalue() == ""


def test_phased_progress_one_line_per_phase():
    s = io.StringIO()
    bar = PhasedProgress(stream=s, tty=False)

    class P:
        def __init__(self, phase, done, total):
            self.phase, self.done, self.total = phase, done, total
    for ph in ("capture", "saving"):
        for k in range(1, 11):
            bar(P(ph, k, 10))
    bar.close()
    assert [ln.split(":")[0] for ln in s.getvalue().splitlines()].count("saving") == 10


def test_a_nights_batch_leaves_a_log(tmp_path):
    log = tmp_path / "night.log"
    out = tmp_path / "sim"
    p = subprocess.run([sys.executable, "-m", "labrig.cli", "sim", "-o", str(out), "--frames", "12",
                        "--log-file", str(log)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "\r" not in p.stderr                                    # stderr is a pipe here: plain lines
    assert "rendering: 48/48 (100%)" in p.stderr
    text = log.read_text()
    assert "labrig.cli: labrig" in text and "sim -o" in text       # the command line
    assert "rendering: 48/48 (100%)" in text and "exit 0" in text
    p = subprocess.run([sys.executable, "-m", "labrig.cli", "info", str(tmp_path / "nope.h5"),
                        "--log-file", str(log)], capture_output=True, text=True)
    assert p.returncode == 1 and "exit 1: TrialFileError" in log.read_text()
    q = subprocess.run([sys.executable, "-m", "labrig.cli", "sim", "-o", str(tmp_path / "q"), "--frames", "2",
                        "-q"], capture_output=True, text=True)
    assert q.returncode == 0 and q.stderr == ""


def test_verbose_shows_info_records(capsys):
    from labrig.logs import configure_logging
    s = io.StringIO()
    undo = configure_logging(verbose=1, stream=s)
    try:
        logging.getLogger("labrig.test").info("hello")
        logging.getLogger("labrig.test").debug("hidden")
    finally:
        undo()
    assert "hello" in s.getvalue() and "hidden" not in s.getvalue()
    logging.getLogger("labrig.test").warning("after undo")
    assert "after undo" not in s.getvalue()
