"""What a trial produced, per camera and overall: the TrialSummary returned by the recorder.

Why it exists: a trial that "looks fine" but lost a frame in one camera is the
worst failure; the summary says, for every camera, how many frames were
expected and received and exactly which pulses are missing, next to the
triggerbox's own pulse count, the achieved rate and the save throughput. It is
stored in the trial file (``/summary``) and printed by ``labrig record``.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from labrig.conventions import ranges  # noqa: F401 (re-exported)


@dataclasses.dataclass
class CameraSummary:
    name: str
    expected: int
    received: int
    missing_pulses: list[int]
    counters: dict = dataclasses.field(default_factory=dict)
    events: list[dict] = dataclasses.field(default_factory=list)
    achieved_rate_hz: float = float("nan")
    error: str = ""

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["missing_pulses"] = ranges(self.missing_pulses)
        d["n_missing"] = len(self.missing_pulses)
        return d


@dataclasses.dataclass
class TrialSummary:
    path: Path | None
    complete: bool
    reason: str
    n_frames: int
    rate_hz: float                 # rate the box was set to (actual timer rate)
    pulses_emitted: int | None     # the triggerbox's own count (None: box unreachable)
    cameras: list[CameraSummary]
    achieved_rate_hz: float = float("nan")   # from camera timestamps
    duration_s: float = float("nan")         # first to last pulse + one period
    capture_s: float = float("nan")
    save_s: float = float("nan")
    save_mode: str = ""
    bytes_written: int = 0
    rgb_bytes: int = 0
    raw_bytes: int = 0
    warnings: list[str] = dataclasses.field(default_factory=list)
    raw_safe_s: float = float("nan")         # last pulse -> every raw frame on disk (fsynced)
    rgb_ready_s: float = float("nan")        # last pulse -> every RGB row written
    rgb_pending: int = 0                     # frames on disk whose RGB is not made yet (resumable)

    @property
    def frames_received(self) -> int:
        return sum(c.received for c in self.cameras)

    @property
    def frames_expected(self) -> int:
        return sum(c.expected for c in self.cameras)

    @property
    def save_mb_s_rgb(self) -> float:
        return self.rgb_bytes / 1e6 / self.save_s if self.save_s > 0 else float("nan")

    @property
    def save_mb_s_raw(self) -> float:
        return self.raw_bytes / 1e6 / self.save_s if self.save_s > 0 else float("nan")

    def to_dict(self) -> dict:
        d = {k: v for k, v in dataclasses.asdict(self).items() if k != "cameras"}
        d["path"] = str(self.path) if self.path else ""
        d["cameras"] = [c.to_dict() for c in self.cameras]
        d["frames_expected"], d["frames_received"] = self.frames_expected, self.frames_received
        d["save_mb_s_rgb"], d["save_mb_s_raw"] = self.save_mb_s_rgb, self.save_mb_s_raw
        return d

    def format(self) -> str:
        """Human-readable summary (several lines) for the CLI and logs."""
        status = "complete" if self.complete else f"INCOMPLETE: {self.reason}"
        lines = [f"trial {status}",
                 f"  file: {self.path}",
                 f"  pulses: {self.pulses_emitted if self.pulses_emitted is not None else '?'} emitted of "
                 f"{self.n_frames} at {self.rate_hz:.3f} Hz; achieved {self.achieved_rate_hz:.3f} Hz "
                 f"over {self.duration_s:.3f} s",
                 f"  saved {self.bytes_written / 1e6:.1f} MB in {self.save_s:.2f} s ({self.save_mode}): "
                 f"{self.save_mb_s_rgb:.0f} MB/s RGB, {self.save_mb_s_raw:.0f} MB/s raw; raw frames safe "
                 f"{self.raw_safe_s:.2f} s and RGB ready {self.rgb_ready_s:.2f} s after the last pulse"]
        if self.rgb_pending:
            lines.append(f"  RGB not made for {self.rgb_pending} frames (raw frames are on disk): "
                         f"labrig record --resume-save {self.path}")
        for c in self.cameras:
            miss = ranges(c.missing_pulses)
            lines.append(f"  {c.name}: {c.received}/{c.expected} frames on disk"
                         + (f", missing pulses {miss}" if miss else "")
                         + (f", skipped counters {c.counters}" if any(c.counters.get(k) for k in
                            ("transport_skipped", "api_skipped", "missed_triggers")) else "")
                         + (f" [{c.error}]" if c.error else ""))
        lines += [f"  warning: {w}" for w in self.warnings]
        return "\n".join(lines)


def achieved_rate(pulses: np.ndarray, cam_ts: np.ndarray) -> float:
    """Pulse rate implied by camera timestamps of received frames at pulse numbers *pulses*."""
    ok = np.isfinite(cam_ts)
    p, t = pulses[ok], cam_ts[ok]
    if len(p) < 2 or t[-1] <= t[0]:
        return float("nan")
    return float((p[-1] - p[0]) / (t[-1] - t[0]))
