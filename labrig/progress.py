"""The one progress display of labrig's long commands, terminal-aware.

A :class:`Progress` is a ``progress(done, total, note="")`` callable (the
callback signature the core's long operations take). What it draws depends on
where its stream goes:

* a terminal: one bar redrawn in place with ``\\r`` (at most every
  ``interval_s``), finished with a newline;
* anything else (a log file, a pipe, CI): plain lines, one each time another
  ``step_percent`` of the work is done, and one at the end, so a log holds a
  few readable lines instead of hundreds of ``\\r`` updates on one line;
* ``enabled=False`` (``-q``): nothing.

Each plain line is also logged (logger ``labrig.progress``, level INFO,
marked so the console handler of :mod:`labrig.logs` skips it) and so lands
in a ``--log-file``.
"""
from __future__ import annotations

import logging
import sys
import time
from typing import Callable, TextIO

logger = logging.getLogger(__name__)

PROGRESS_MARK = "labrig_progress"
"""Attribute set on progress log records (the console handler drops them: the bar is already shown)."""


def _fmt_s(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min"


class Progress:
    """``progress(done, total, note="")``: a bar on a terminal, a few plain lines elsewhere."""

    def __init__(self, label: str, *, stream: TextIO | None = None, enabled: bool = True,
                 tty: bool | None = None, width: int = 30, interval_s: float = 0.2,
                 step_percent: float = 10.0, clock: Callable[[], float] = time.monotonic):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty()) if tty is None else tty
        self.width, self.interval_s, self.step = width, interval_s, step_percent
        self.clock = clock
        self._t0: float | None = None
        self._last_draw = -1e300
        self._next_pct = 0.0
        self._open = False          # a \r line is on screen without its newline
        self._finished = False
        self._done = 0

    def __call__(self, done: int, total: int, note: str = "") -> None:
        now = self.clock()
        if self._t0 is None or done < self._done:
            self._t0, self._next_pct, self._finished = now, 0.0, False
        self._done = done
        total = max(int(total), 1)
        pct = 100.0 * done / total
        elapsed = now - self._t0
        eta = elapsed / done * (total - done) if done else float("nan")
        at_end = done >= total
        if pct >= self._next_pct or (at_end and not self._finished):
            text = f"{self.label}: {done}/{total} ({pct:.0f}%)"
            text += f", {_fmt_s(elapsed)} elapsed" if at_end else (f", eta {_fmt_s(eta)}" if done else "")
            if note:
                text += f"  {note}"
            logger.info(text, extra={PROGRESS_MARK: True})
            if self.enabled and not self.tty:
                self._write(text + "\n")
            while self._next_pct <= pct:
                self._next_pct += self.step
        if self.enabled and self.tty and (at_end or now - self._last_draw >= self.interval_s):
            k = int(self.width * min(done, total) / total)
            line = f"\r{self.label} [{'#' * k}{'.' * (self.width - k)}] {done}/{total}"
            if done and not at_end:
                line += f"  eta {_fmt_s(eta)}"
            if note:
                line += f"  {note}"
            self._open = self._write(line + "\x1b[K")
            self._last_draw = now
            if at_end:
                self.close()
        if at_end:
            self._finished = True

    def close(self) -> None:
        """End the bar's line (call when the work stops early, e.g. on an error)."""
        if self._open:
            self._write("\n")
            self._open = False

    def _write(self, text: str) -> bool:
        """Write and flush; a terminal that went away (SIGHUP, a closed pipe) silences the bar
        instead of ending the work it reports on."""
        try:
            self.stream.write(text)
            self.stream.flush()
            return True
        except (OSError, ValueError):
            self.enabled = False
            return False


def progress_for(args, label: str) -> Progress:
    """The Progress of a command: silent with ``-q`` (``args.quiet``)."""
    return Progress(label, enabled=not getattr(args, "quiet", False))


class PhasedProgress:
    """``progress(p)`` for reports with ``p.phase``, ``p.done``, ``p.total`` (the recorder's):
    one :class:`Progress` per phase, each closed when the next phase starts."""

    def __init__(self, prefix: str = "", **options):
        self.prefix, self.options = prefix, options
        self.bars: dict[str, Progress] = {}
        self.current: Progress | None = None

    def __call__(self, p) -> None:
        bar = self.bars.get(p.phase)
        if bar is None:
            if self.current is not None:
                self.current.close()
            bar = self.bars[p.phase] = Progress(f"{self.prefix}{p.phase}", **self.options)
        self.current = bar
        bar(p.done, p.total)

    def close(self) -> None:
        if self.current is not None:
            self.current.close()
