"""What the recorder asks the triggerbox around a trial: is it there, how many pulses did it send.

Why it exists: when every camera falls silent, only the box can tell whether a
camera failed or the pulses stopped (box unplugged or halted). The box's own
pulse count after the trial is the reference the per-camera frame counts are
compared with, and its settings go into the trial file.
"""
from __future__ import annotations

from labrig.errors import DeviceError


def pulses_emitted(box) -> int:
    """Pulses sent since the last reset, from the box's count (raises DeviceError if it does not answer)."""
    _, count, _, _ = box.query()
    return int(count - getattr(box, "first_pulse_count", 0))


def diagnose_stall(box, camera: str, last: int, stall: float, n_pulses: int | None = None) -> str | None:
    """The reason to give when *camera* delivered nothing for *stall* s after pulse *last*.

    None when the box has already sent all *n_pulses*: the camera is not
    stalled, the frames it did not deliver (e.g. the last one lost in
    transport) are missing rows.
    """
    try:
        emitted = pulses_emitted(box)
    except DeviceError as exc:
        return (f"the triggerbox stopped responding (unplugged?) after pulse {last}; "
                f"no frames for {stall:.1f} s: {exc}")
    if n_pulses is not None and emitted >= n_pulses:
        return None
    if emitted <= last + 1:
        return f"the triggerbox stopped sending pulses after pulse {emitted - 1}"
    return (f"camera {camera} stopped delivering frames: none for {stall:.1f} s after pulse {last} "
            f"while the triggerbox has sent {emitted} pulses")


def report(box, port: str, n_pulses: int, clock_samples: int = 3) -> tuple[int | None, dict]:
    """(pulses emitted or None when unreachable, settings dict for the trial file); adds clock samples.

    The first value is capped at *n_pulses*; ``settings["pulses_emitted_total"]``
    keeps the box's own count, so pulses past N (a Straw Lab box stopped by
    the host with S2) are recorded as ``extra_pulses``.
    """
    emitted = total = None
    try:
        total = max(0, pulses_emitted(box))
        emitted = min(n_pulses, total)
        for _ in range(clock_samples):
            box.sample_clock()
    except DeviceError:
        pass
    at_bottom = bool(getattr(getattr(box, "host_stop", None), "at_bottom", False))   # set by a finished stop only
    settings = {"port": str(port), "version": getattr(box, "version", None),
                "extensions": getattr(box, "extensions", None), "rate_hz": float(box.rate_hz),
                "prescaler": getattr(box, "prescaler", None), "icr1": getattr(box, "icr1", None),
                "first_pulse_count": getattr(box, "first_pulse_count", None), "n_pulses": n_pulses,
                "pulses_emitted": emitted, "pulses_emitted_total": total,
                "extra_pulses": None if total is None else max(0, total - n_pulses),
                # the host's S2 read TCNT1 = 0: D9 may have been high (a pulse the box never counts)
                "uncounted_pulse_possible": at_bottom,
                "stop": "firmware (exactly N)" if getattr(box, "extensions", 0) else "host (S2 at pulse N)",
                "emulated": getattr(box, "emulator", None) is not None}
    return emitted, settings


def emitted_at_most(settings: dict) -> int | None:
    """The most electrical pulses the box can have sent: its count, plus the one it may not count."""
    total = settings.get("pulses_emitted_total")
    if total is None:
        return None
    return int(total) + (1 if settings.get("uncounted_pulse_possible") else 0)


def extra_pulse_warnings(settings: dict) -> list[str]:
    """A summary line for pulses the box sent after the trial's N (kept out of every camera's rows)."""
    extra = settings.get("extra_pulses")
    if not extra:
        return []
    n = settings.get("n_pulses")
    return [f"the triggerbox emitted {extra} pulse(s) after the trial's {n} ({settings.get('stop')}): "
            f"pulses 0..{n - 1} are kept in every camera, frames of later pulses are not stored"]
