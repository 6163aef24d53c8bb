"""Can the sensor take a frame at every trigger? Exposure plus readout against the trigger period.

Why it exists: a camera that is still reading out when the next trigger
comes misses it, and its counter does not advance, so every later frame sits
one row early (the counter-first mapper can only report it afterwards). The
check used to be "exposure < period", which at 250 Hz passes settings that
leave the sensor no time to read out. Here the minimum trigger period is
exposure + readout of the ROI's lines (non-overlapped exposure, the safe
case for a frame-start trigger), from the sensor's line timing.

Sensor timings are data (:data:`TIMINGS`), keyed by the start of the camera's
model name (Ximea ``device_name``, e.g. ``MQ022CG-CM``). MQ022 (xiQ, CMOSIS
CMV2000): the line time and frame overhead below reproduce the xiQ manual's
example timing as quoted in the project's reference notes - 700 lines with a
1 ms exposure need a trigger period of about 3.8 ms, ~5% margin at 250 Hz.
They are a model, not a measurement: confirm on hardware (``labrig doctor``
prints the figures; a camera's ``missed_triggers`` counter shows a miss).
"""
from __future__ import annotations

import dataclasses

from labrig.errors import RecordingError


@dataclasses.dataclass(frozen=True)
class SensorTiming:
    model: str
    line_us: float          # readout time per sensor line (8-bit)
    overhead_us: float      # per frame, beyond the lines

    def readout_us(self, lines: int) -> float:
        return self.overhead_us + lines * self.line_us

    def min_period_us(self, exposure_us: float, lines: int) -> float:
        return exposure_us + self.readout_us(lines)


TIMINGS = {
    "MQ022": SensorTiming("MQ022 (xiQ, CMOSIS CMV2000)", line_us=3.9, overhead_us=70.0),
}


def timing_for(model: str | None) -> SensorTiming | None:
    """The timing of a camera model (by name prefix), or None when labrig does not know it."""
    if not model:
        return None
    for key, t in TIMINGS.items():
        if model.upper().startswith(key):
            return t
    return None


@dataclasses.dataclass(frozen=True)
class TimingReport:
    camera: str
    model: str | None
    exposure_us: float
    lines: int
    period_us: float
    readout_us: float | None         # None: unknown sensor
    min_period_us: float             # exposure alone when the sensor is unknown

    @property
    def ok(self) -> bool:
        return self.min_period_us < self.period_us

    @property
    def margin(self) -> float:
        """Fraction of the period left over (negative: the sensor cannot keep up)."""
        return 1.0 - self.min_period_us / self.period_us

    def describe(self) -> str:
        if self.readout_us is None:
            return (f"exposure {self.exposure_us:.0f} us vs period {self.period_us:.0f} us "
                    f"(sensor {self.model or '?'} unknown: readout not checked)")
        return (f"exposure {self.exposure_us:.0f} us + readout {self.readout_us:.0f} us ({self.lines} lines) = "
                f"{self.min_period_us:.0f} us vs period {self.period_us:.0f} us ({self.margin:+.1%} margin)")

    def error(self) -> str:
        """The message when not ok: which limit, and what to change."""
        max_exp = self.period_us - (self.readout_us or 0.0)
        hz = 1e6 / self.min_period_us
        if self.readout_us is None:
            return (f"camera {self.camera}: exposure {self.exposure_us:.0f} us is not shorter than the pulse period "
                    f"{self.period_us:.0f} us at {1e6 / self.period_us:g} Hz")
        return (f"camera {self.camera}: the sensor cannot take a frame at every trigger: exposure "
                f"{self.exposure_us:.0f} us + readout {self.readout_us:.0f} us of {self.lines} lines "
                f"({self.model}) = {self.min_period_us:.0f} us, longer than the pulse period {self.period_us:.0f} us "
                f"at {1e6 / self.period_us:g} Hz; use an exposure below {max(0.0, max_exp):.0f} us, fewer ROI "
                f"lines, or a rate below {hz:.1f} Hz")


def report(camera: str, model: str | None, exposure_us: float, lines: int, rate_hz: float) -> TimingReport:
    t = timing_for(model)
    period = 1e6 / rate_hz
    if t is None:
        return TimingReport(camera, model, exposure_us, lines, period, None, exposure_us)
    return TimingReport(camera, t.model, exposure_us, lines, period, t.readout_us(lines),
                        t.min_period_us(exposure_us, lines))


def check_camera(cam, rate_hz: float) -> TimingReport:
    """RecordingError unless camera *cam* (a labrig Camera) can take a frame at every pulse at *rate_hz*."""
    r = report(cam.name, getattr(cam, "sensor_model", None), cam.settings.exposure_us, cam.height, rate_hz)
    if not r.ok:
        raise RecordingError(r.error())
    return r
