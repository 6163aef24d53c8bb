"""Elapsed and remaining time of a wait, as the phase lines show it: "12.3 s elapsed, ~4 s left"."""
from __future__ import annotations


def clock(seconds: float) -> str:
    """3.2 -> '3.2 s', 75 -> '1 min 15 s', 4000 -> '1 h 06 min'."""
    s = max(0.0, float(seconds))
    if s < 60:
        return f"{s:.1f} s"
    if s < 3600:
        return f"{int(s // 60)} min {int(s % 60):02d} s"
    return f"{int(s // 3600)} h {int(s % 3600 // 60):02d} min"


def eta_text(elapsed: float, done: float, total: float, since: float | None = None,
             done_at_since: float = 0.0) -> str:
    """'E elapsed, ~R left' from the pace so far (pace measured from ``since``, when work started);
    'E elapsed' alone until there is a pace to go by."""
    text = f"{clock(elapsed)} elapsed"
    work = elapsed if since is None else elapsed - since
    moved = done - done_at_since
    if total > 0 and moved > 0 and work > 0 and done < total:
        text += f", ~{clock((total - done) * work / moved)} left"
    return text


class Wait:
    """One wait without a known length (loading, fitting, saving) on a status line: 'fitting ... 2.3 s
    elapsed'. The screen starts it, its timer asks ``text()`` and shows it, and any final message ends it."""

    def __init__(self, clock_fn=None) -> None:
        import time
        self._now = clock_fn or time.monotonic
        self.label = ""
        self._t0 = 0.0

    def start(self, label: str) -> str:
        self.label, self._t0 = label, self._now()
        return self.text()

    def stop(self) -> None:
        self.label = ""

    @property
    def running(self) -> bool:
        return bool(self.label)

    def text(self) -> str:
        return f"{self.label} ... {clock(self._now() - self._t0)} elapsed" if self.label else ""
