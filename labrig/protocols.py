"""The seams between labrig's layers, as Protocols (structural types: no base class to inherit).

Each names what one side needs of the other, so a test double, the emulator,
the simulator or real hardware can stand behind it:

- :class:`SerialPort`: what the triggerbox link needs of a port (pyserial's
  ``Serial``, the emulator's in-memory port, simavr's pty all fit);
- :class:`TriggerSource`: what the recorder needs of a triggerbox
  (``labrig.triggerbox.client.TriggerBox``);
- :class:`PulseListener` sources: what a simulated camera needs to see pulses;
- :class:`SceneSource`: the scene simulated cameras film (``labrig.sim`` is one,
  injected by the caller: the core does not import the simulator);
- :class:`TrackingSource`: where the tracker gets pixels from (a trial file,
  the simulator, a callable; ``labrig.track.source.as_source`` adapts them).

This module sits in the foundation layer: numpy only, so every layer may use it.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from labrig.geometry.calibration import RigCalibration


@runtime_checkable
class SerialPort(Protocol):
    """A byte port with pyserial's surface (the part the triggerbox link uses)."""

    timeout: float | None

    @property
    def in_waiting(self) -> int: ...

    def read(self, size: int = 1) -> bytes: ...

    def write(self, data: bytes) -> int | None: ...

    def close(self) -> None: ...


@runtime_checkable
class TriggerSource(Protocol):
    """What the recorder needs of a triggerbox: exactly N pulses, the box's own count, a rate."""

    rate_hz: float

    @property
    def connected(self) -> bool: ...

    def query(self) -> tuple[float, int, int, float]:
        """(host time, pulse count, timer count, round trip) of one count query."""
        ...

    def set_rate(self, hz: float) -> float:
        """Set the pulse rate; returns the rate the hardware achieves."""
        ...

    def reset(self) -> None: ...

    def pulses(self, n: int) -> None:
        """Emit exactly *n* pulses from a zeroed count, then stop."""
        ...

    def stop(self) -> None: ...

    def sample_clock(self) -> bool: ...


PulseCallback = Callable[[int, float], None]   # (pulse number, emulator time in s)


@runtime_checkable
class PulseListenerSource(Protocol):
    """Something that tells listeners about each trigger pulse (the triggerbox emulator)."""

    def add_pulse_listener(self, fn: PulseCallback) -> None: ...

    def remove_pulse_listener(self, fn: PulseCallback) -> None: ...


@runtime_checkable
class SceneSource(Protocol):
    """The scene simulated cameras film: a Bayer mosaic of camera *c* at frame *f*."""

    width: int
    height: int

    def render_bayer(self, c: int, f: int) -> np.ndarray: ...


@runtime_checkable
class TrackingSource(Protocol):
    """Where the tracker reads pixels: small RGB crops, None where a camera lost a frame."""

    n_frames: int
    camera_names: list[str]
    camera_sides: list[str]
    size: tuple[int, int]                  # (width, height) in pixels
    calibration: RigCalibration | None

    def is_missing(self, cam: int, frame: int) -> bool: ...

    def crop(self, cam: int, frame: int, x0: int, y0: int, x1: int, y1: int) -> np.ndarray | None: ...
