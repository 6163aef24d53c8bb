"""The camera interface every backend (sim, ximea) implements.

Why it exists: the recorder must treat a simulated camera and a Ximea USB3
camera alike, and must be able to ask what a camera can do without
``isinstance`` checks, so capabilities are declared as data
(:class:`Capabilities`). The base class owns the state machine a real camera
enforces (closed -> open -> armed), so every backend refuses the same misuse:
no settings change while armed, no frames before arming.

Frames are copied into a caller-owned buffer (``get_frame(out=...)``), so the
recorder can hand each camera a slot of its preallocated trial buffer and no
memory is allocated per frame.
"""
from __future__ import annotations

import abc
import dataclasses
import time
from typing import Callable, ClassVar, Literal

import numpy as np

from labrig.conventions import BAYER_PATTERNS
from labrig.errors import ConfigError, DeviceError

TriggerMode = Literal["hardware", "software", "free_run"]
TRIGGER_MODES: tuple[str, ...] = ("hardware", "software", "free_run")


@dataclasses.dataclass(frozen=True)
class Capabilities:
    """What a camera backend can do, as data the recorder and the UI can read."""
    hardware_trigger: bool          # GPI rising edge starts one exposure
    software_trigger: bool          # trigger_software() starts one exposure
    free_run: bool                  # frames at the sensor's own rate (preview)
    roi: bool                       # width/height/offsets settable
    sensor_size: tuple[int, int]    # (width, height) in pixels
    size_increment: tuple[int, int] = (2, 2)     # ROI width/height must be multiples
    offset_increment: tuple[int, int] = (2, 2)   # even offsets keep the Bayer phase
    exposure_range_us: tuple[float, float] = (10.0, 1_000_000.0)
    gain_range_db: tuple[float, float] = (0.0, 24.0)
    first_counter: int = 1          # acquisition counter of the first frame after arm
    hardware_timestamps: bool = True
    skipped_frame_counters: bool = False   # read_counters() reports transport/API skips
    max_rate_hz: float = 1000.0


@dataclasses.dataclass(frozen=True)
class ROI:
    offset_x: int
    offset_y: int
    width: int
    height: int


@dataclasses.dataclass(frozen=True)
class CameraSettings:
    roi: ROI
    exposure_us: float = 1000.0
    gain_db: float = 0.0


@dataclasses.dataclass(frozen=True)
class FrameMeta:
    """Per-frame metadata, as the camera and the host saw it."""
    counter: int            # camera acquisition counter (Ximea acq_nframe): reset only by arm()
    cam_timestamp: float    # s, camera clock (NaN when the camera has none)
    host_time: float        # s, host clock at receipt (time.time() base)
    frame_number: int = -1  # camera's other frame counter (Ximea nframe), -1 = none
    width: int = 0
    height: int = 0


def validate_settings(settings: CameraSettings, caps: Capabilities) -> None:
    """Raise ConfigError unless *settings* fit the camera's declared capabilities."""
    r = settings.roi
    sw, sh = caps.sensor_size
    iw, ih = caps.size_increment
    ox, oy = caps.offset_increment
    if r.width <= 0 or r.height <= 0:
        raise ConfigError(f"ROI size must be positive, got {r.width}x{r.height}")
    if r.offset_x < 0 or r.offset_y < 0 or r.offset_x + r.width > sw or r.offset_y + r.height > sh:
        raise ConfigError(f"ROI {r} does not fit the {sw}x{sh} sensor")
    if r.width % iw or r.height % ih:
        raise ConfigError(f"ROI size {r.width}x{r.height} must be a multiple of {iw}x{ih}")
    if r.offset_x % ox or r.offset_y % oy:
        raise ConfigError(f"ROI offsets ({r.offset_x}, {r.offset_y}) must be multiples of "
                          f"({ox}, {oy}) to keep the Bayer phase")
    lo, hi = caps.exposure_range_us
    if not lo <= settings.exposure_us <= hi:
        raise ConfigError(f"exposure {settings.exposure_us} us outside {lo}..{hi} us")
    lo, hi = caps.gain_range_db
    if not lo <= settings.gain_db <= hi:
        raise ConfigError(f"gain {settings.gain_db} dB outside {lo}..{hi} dB")


class Camera(abc.ABC):
    """One camera. Subclasses implement the ``_``-prefixed hooks; this class checks state.

    Life cycle: ``open()`` -> ``configure()`` / ``set_trigger()`` -> ``arm()``
    -> ``get_frame()`` ... -> ``stop()`` -> ``read_counters()`` -> ``close()``.
    """

    CAPS: ClassVar[Capabilities]
    BACKEND: ClassVar[str]

    def __init__(self, name: str, *, bayer: str = "RGGB", side: str = "right", serial: str = "",
                 clock: Callable[[], float] = time.time):
        if bayer not in BAYER_PATTERNS:
            raise ConfigError(f"camera {name}: unknown Bayer pattern {bayer!r}; expected one of {BAYER_PATTERNS}")
        self.name, self.bayer, self.side, self.serial = name, bayer, side, serial
        self.clock = clock
        self.state: Literal["closed", "open", "armed"] = "closed"
        w, h = self.CAPS.sensor_size
        self.settings = CameraSettings(ROI(0, 0, w, h))
        self.trigger_mode: TriggerMode = "hardware"
        self.sensor_model: str | None = None    # model name for the sensor timing (e.g. "MQ022CG-CM")

    @property
    def capabilities(self) -> Capabilities:
        return self.CAPS

    @property
    def width(self) -> int:
        return self.settings.roi.width

    @property
    def height(self) -> int:
        return self.settings.roi.height

    @property
    def frame_shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    # ---- life cycle
    def open(self) -> "Camera":
        if self.state != "closed":
            return self
        self._open()
        self.state = "open"
        return self

    def configure(self, settings: CameraSettings) -> None:
        self._need("open", "change settings")
        validate_settings(settings, self.CAPS)
        self._configure(settings)
        self.settings = settings

    def set_trigger(self, mode: TriggerMode) -> None:
        """Choose the trigger; must happen before arm() (a real camera refuses it while acquiring)."""
        self._need("open", "change the trigger")
        if mode not in TRIGGER_MODES:
            raise ConfigError(f"unknown trigger mode {mode!r}; expected one of {TRIGGER_MODES}")
        supported = {"hardware": self.CAPS.hardware_trigger, "software": self.CAPS.software_trigger,
                     "free_run": self.CAPS.free_run}
        if not supported[mode]:
            raise DeviceError(f"camera {self.name} ({self.BACKEND}) does not support {mode} trigger")
        self._set_trigger(mode)
        self.trigger_mode = mode

    def arm(self) -> None:
        """Start acquisition: from now on each trigger makes one frame; counters restart."""
        self._need("open", "arm")
        self._arm()
        self.state = "armed"

    def get_frame(self, out: np.ndarray | None = None, timeout_s: float = 1.0) -> tuple[np.ndarray, FrameMeta]:
        """Wait up to *timeout_s* for the next frame, copy it into *out* (allocated if None).

        Raises DeviceTimeoutError when no frame comes, DeviceDisconnectedError
        when the camera went away, DeviceError when not armed.
        """
        if self.state != "armed":
            raise DeviceError(f"camera {self.name}: get_frame before arm() (no acquisition running)")
        if out is None:
            out = np.empty(self.frame_shape, np.uint8)
        elif out.shape != self.frame_shape or out.dtype != np.uint8:
            raise ValueError(f"camera {self.name}: out buffer {out.shape} {out.dtype} != {self.frame_shape} uint8")
        meta = self._get_frame(out, float(timeout_s))
        return out, meta

    def trigger_software(self) -> None:
        if self.state != "armed" or self.trigger_mode != "software":
            raise DeviceError(f"camera {self.name}: software trigger needs arm() in software trigger mode")
        self._trigger_software()

    def stop(self) -> None:
        if self.state == "armed":
            self.state = "open"
            self._stop()

    def read_counters(self) -> dict[str, int]:
        """Skipped-frame / missed-trigger counters of the last acquisition (read after stop())."""
        if self.state == "closed":
            raise DeviceError(f"camera {self.name} is closed")
        return self._read_counters()

    def close(self) -> None:
        if self.state == "closed":
            return
        try:
            self.stop()
        finally:
            self.state = "closed"
            self._close()

    def __enter__(self):
        return self.open()

    def __exit__(self, *exc):
        self.close()

    def _need(self, state: str, what: str) -> None:
        if self.state != state:
            raise DeviceError(f"camera {self.name}: cannot {what} while {self.state} (needs {state})")

    def describe(self) -> dict:
        r = self.settings.roi
        return {"name": self.name, "backend": self.BACKEND, "serial": self.serial, "bayer": self.bayer,
                "side": self.side, "roi": dataclasses.asdict(r), "exposure_us": self.settings.exposure_us,
                "gain_db": self.settings.gain_db, "trigger": self.trigger_mode}

    # ---- backend hooks
    @abc.abstractmethod
    def _open(self) -> None: ...

    @abc.abstractmethod
    def _configure(self, settings: CameraSettings) -> None: ...

    @abc.abstractmethod
    def _set_trigger(self, mode: TriggerMode) -> None: ...

    @abc.abstractmethod
    def _arm(self) -> None: ...

    @abc.abstractmethod
    def _get_frame(self, out: np.ndarray, timeout_s: float) -> FrameMeta: ...

    @abc.abstractmethod
    def _trigger_software(self) -> None: ...

    @abc.abstractmethod
    def _stop(self) -> None: ...

    @abc.abstractmethod
    def _read_counters(self) -> dict[str, int]: ...

    @abc.abstractmethod
    def _close(self) -> None: ...
