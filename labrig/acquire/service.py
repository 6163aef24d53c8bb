"""Acquisition use cases shared by the terminal UI and the CLI: open the rig, record, rig status, trial report.

Why it exists: the UI must not assemble devices, recorder and preview
itself. :func:`open_live_rig` opens the rig with its live view,
:func:`record` records one trial with the live view paused and the preview
fed by the recorder, :func:`rig_status` says what the devices are doing (a
running trial included), and :func:`trial_report` reads what a trial holds
back from its file, so every summary shown agrees with the file.
"""
from __future__ import annotations

import dataclasses
import logging
import threading
from pathlib import Path

import numpy as np

from labrig.acquire.live import IDLE_SHARE, RECORDING_SHARE, LiveRig
from labrig.acquire.rig import open_rig
from labrig.acquire.summary import ranges
from labrig.store.trial import TrialMeta, open_trial

logger = logging.getLogger(__name__)

__all__ = ["CameraReport", "LiveRig", "TrialReport", "finish_unfinished", "open_live_rig", "record",
           "rig_status", "trial_report"]


def open_live_rig(config, factory=None, **kw) -> LiveRig:
    """Open every device of ``config`` (``factory(config)`` instead of open_rig when given), at the trial rate."""
    rig = (factory or open_rig)(config)
    try:
        rig.box.set_rate(config.triggerbox.rate_hz)     # show the trial rate, not the boot rate
        return LiveRig(rig, **kw)
    except BaseException:
        rig.close()
        raise


def record(live: LiveRig, meta: TrialMeta, n_frames: int, path, *, cancel: threading.Event,
           progress=None) -> "TrialReport":
    """Record one trial (blocking): live view paused, preview fed by the recorder at a small CPU share.

    The recorder closes the file whatever happens (incomplete, with the
    reason); the report is read back from that file.
    """
    live.pause_live()
    live.recording.set()
    live.throttle.set_share(RECORDING_SHARE)
    try:
        rec = live.rig.recorder(preview=live.preview)
        summary = rec.record(meta, n_frames, path=path, cancel=cancel, progress=progress or (lambda p: None))
    finally:
        live.recording.clear()
        live.throttle.set_share(IDLE_SHARE)
    return trial_report(summary.path or path, capture_s=summary.capture_s, save_s=summary.save_s,
                        bytes_written=summary.bytes_written, warnings=summary.warnings)


def finish_unfinished(data_dir, *, cancel: threading.Event | None = None, say=None, progress=None) -> int:
    """Finish every unfinished trial under *data_dir* that no live process is writing (a recorder killed
    or crashed): the frames its shared-memory ring still held are written, RGB is made, the file gets its
    final name. *say(line)* gets one line before and one after each; *progress(done, total)* the debayering.
    Returns how many were finished. One damaged leftover is reported and does not block the others."""
    from labrig.acquire.saving import resume_save
    from labrig.store.trial import find_partials, partial_in_use
    say = say or (lambda line: None)
    n = 0
    for p in find_partials(data_dir):
        if cancel is not None and cancel.is_set():
            break
        if partial_in_use(p):
            continue
        say(f"finishing the unfinished trial {p} first")
        try:
            say(resume_save(p, cancel=cancel, progress=progress).format())
            n += 1
        except Exception as exc:  # noqa: BLE001 - one damaged leftover must not block recording
            logger.warning("could not finish %s: %s", p, exc)
            say(f"could not finish {p}: {exc}")
    return n


@dataclasses.dataclass
class CameraReport:
    name: str
    expected: int
    received: int
    missing_pulses: list[int]
    achieved_rate_hz: float

    @property
    def missing_text(self) -> str:
        return ranges(self.missing_pulses) or "-"


@dataclasses.dataclass
class TrialReport:
    """A trial as its file holds it: status, the triggerbox's pulse count, frames per camera, rates."""
    path: Path
    complete: bool
    reason: str
    n_frames: int                      # pulses asked for
    rate_hz: float                     # the box's timer rate
    pulses_emitted: int | None         # the box's own count (None: not known)
    cameras: list[CameraReport]
    captured_s: float                  # first to last captured frame + one period (camera clocks)
    capture_s: float = float("nan")    # wall-clock time of the capture phase
    save_s: float = float("nan")
    bytes_written: int = 0
    warnings: list[str] = dataclasses.field(default_factory=list)

    @property
    def frames_received(self) -> int:
        return max((c.received for c in self.cameras), default=0)

    def lines(self) -> list[str]:
        """The summary, consistent with the file: what was asked, emitted, captured, and at what rate."""
        status = "complete" if self.complete else f"INCOMPLETE: {self.reason}"
        emitted = ("triggerbox count unknown" if self.pulses_emitted is None
                   else f"triggerbox emitted {self.pulses_emitted} of {self.n_frames} pulses")
        got = min((c.received for c in self.cameras), default=0)
        best = self.frames_received
        captured = (f"{got} of {self.n_frames} frames in every camera" if got == best
                    else f"{got}-{best} of {self.n_frames} frames per camera")
        if not self.complete and self.pulses_emitted is not None and self.pulses_emitted > best:
            captured += " (delivered before the trial ended)"
        rates = [c.achieved_rate_hz for c in self.cameras if np.isfinite(c.achieved_rate_hz)]
        rate = (f"achieved {np.median(rates):.2f} Hz over the {self.captured_s:.3f} s captured"
                if rates and np.isfinite(self.captured_s) else "rate not measurable (fewer than 2 frames)")
        out = [f"trial {status}", f"  {self.path}",
               f"  {emitted} · {captured} · set {self.rate_hz:g} Hz, {rate}"]
        if np.isfinite(self.capture_s) or np.isfinite(self.save_s):
            out.append(f"  capture {self.capture_s:.1f} s, saving {self.save_s:.1f} s, "
                       f"{self.bytes_written / 1e6:.1f} MB written")
        for c in self.cameras:
            if c.missing_pulses:
                out.append(f"  {c.name}: {c.received}/{c.expected}, missing pulses {c.missing_text[:60]}")
        out += [f"  warning: {w}" for w in self.warnings]
        return out

    def format(self) -> str:
        return "\n".join(self.lines())


def trial_report(path, **extra) -> TrialReport:
    """Read a trial file back: per camera frames received, missing pulses and the rate from camera clocks."""
    with open_trial(path) as r:
        cams, spans = [], []
        for i, spec in enumerate(r.cameras):
            missing = np.asarray(r.missing(i), bool)
            got = np.flatnonzero(~missing)
            ts = np.asarray(r.camera_timestamps(i), float)[got]
            ok = np.isfinite(ts)
            p, t = got[ok], ts[ok]
            rate = float((p[-1] - p[0]) / (t[-1] - t[0])) if len(p) >= 2 and t[-1] > t[0] else float("nan")
            if len(t):
                spans.append(float(t[-1] - t[0]) + 1.0 / r.rate_hz)
            cams.append(CameraReport(spec.name, r.n_frames, int(len(got)), [int(k) for k in np.flatnonzero(missing)],
                                     rate))
        settings = r.triggerbox_settings or {}
        emitted = settings.get("pulses_emitted")
        summary = r.summary or {}
        warnings = extra.pop("warnings", None)
        report = TrialReport(Path(path), r.complete, r.reason, r.n_frames, r.rate_hz,
                             None if emitted is None else int(emitted), cams,
                             float(np.median(spans)) if spans else float("nan"),
                             warnings=list(summary.get("warnings", []) if warnings is None else warnings))
    for k, v in extra.items():
        setattr(report, k, v)
    if not np.isfinite(report.capture_s) and "capture_s" in summary:
        report.capture_s, report.save_s = float(summary["capture_s"]), float(summary.get("save_s", np.nan))
        report.bytes_written = int(summary.get("bytes_written", 0))
    return report


def rig_status(live: LiveRig | None) -> dict:
    """What the devices are doing, for a status display: triggerbox line and each camera's state."""
    if live is None:
        return {"box": "triggerbox: [b red]not connected[/]", "cameras": {}}
    box = live.box
    if box is None:
        line = "triggerbox: [b red]not connected[/]"
    elif not getattr(box, "connected", False):
        line = "triggerbox: [b red]DISCONNECTED[/] " + (f"({box.last_error})" if box.last_error else "")
    else:
        rate = box.rate_hz() if callable(box.rate_hz) else box.rate_hz
        link = getattr(box, "port", None)
        port = "emulator" if box.emulator is not None else (getattr(link, "port", None) or getattr(link, "name", ""))
        if live.recording.is_set():
            clock = "clock fit after the trial"      # the fit is re-made from the trial's samples
            run = "[b]recording[/]"
        else:
            fit = getattr(box.clock, "fit", {}) or {}
            clock = (f"clock residual {fit['residual_rms'] * 1e6:.0f} µs rms ({fit.get('n_used', 0)} samples)"
                     if fit.get("valid") else "clock: no fit yet")
            run = "running" if box.running else "stopped"
        line = (f"triggerbox: [b green]connected[/] {port} · firmware protocol {box.version} · "
                f"rate {rate:.2f} Hz · {run} · {clock}")
    states = {}
    for c in live.cameras:
        state = getattr(c, "state", "open")
        if live.recording.is_set() and state == "armed":
            state = "recording"
        elif live.live and state == "armed":
            state = "live view"
        states[c.name] = state
    return {"box": line, "cameras": states}
