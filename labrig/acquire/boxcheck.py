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


def diagnose_stall(box, camera: str, last: int, stall: float) -> str:
    """The reason to give when *camera* delivered nothing for *stall* s after pulse *last*."""
    try:
        emitted = pulses_emitted(box)
    except DeviceError as exc:
        return (f"the triggerbox stopped responding (unplugged?) after pulse {last}; "
                f"no frames for {stall:.1f} s: {exc}")
    if emitted <= last + 1:
        return f"the triggerbox stopped sending pulses after pulse {emitted - 1}"
    return (f"camera {camera} stopped delivering frames: none for {stall:.1f} s after pulse {last} "
            f"while the triggerbox has sent {emitted} pulses")


def report(box, port: str, n_pulses: int, clock_samples: int = 3) -> tuple[int | None, dict]:
    """(pulses emitted or None when unreachable, settings dict for the trial file); adds clock samples."""
    emitted = None
    try:
        emitted = max(0, min(n_pulses, pulses_emitted(box)))
        for _ in range(clock_samples):
            box.sample_clock()
    except DeviceError:
        pass
    settings = {"port": str(port), "version": getattr(box, "version", None),
                "extensions": getattr(box, "extensions", None), "rate_hz": float(box.rate_hz),
                "prescaler": getattr(box, "prescaler", None), "icr1": getattr(box, "icr1", None),
                "first_pulse_count": getattr(box, "first_pulse_count", None), "n_pulses": n_pulses,
                "pulses_emitted": emitted, "emulated": getattr(box, "emulator", None) is not None}
    return emitted, settings
