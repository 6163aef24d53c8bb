"""The rig config (rig.toml): pydantic models, loading, checking, a commented default.

One TOML file describes a rig: its name, where trials go, the triggerbox, the
cameras, the calibration object and calibration, and the tracking parameters
(the paper's defaults). ``load_config`` reports every problem with the field
path (unknown keys, wrong types, impossible values) as one ConfigError.
"""
from __future__ import annotations

import json
import os
import re
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, ValidationError, field_validator, model_validator

from labrig.conventions import DEFAULT_CAMERA_NAMES, DEFAULT_CAMERA_SIDES, SENSOR_HEIGHT, SENSOR_WIDTH
from labrig.errors import ConfigError


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True, allow_inf_nan=False)


class ROI(_Strict):
    """Region of interest on the sensor; offsets even so the Bayer phase is kept."""
    offset_x: int = Field(0, ge=0)
    offset_y: int = Field(0, ge=0)
    width: int = Field(SENSOR_WIDTH, gt=0, le=8192)
    height: int = Field(SENSOR_HEIGHT, gt=0, le=8192)

    @model_validator(mode="after")
    def _even(self):
        for name in ("offset_x", "offset_y", "width", "height"):
            if getattr(self, name) % 2:
                raise ValueError(f"{name}={getattr(self, name)} must be even to keep the Bayer phase")
        return self


class CameraConfig(_Strict):
    name: str = Field(pattern=r"^[A-Za-z0-9_\-]{1,32}$")
    backend: Literal["sim", "ximea"] = "sim"
    serial: str = ""
    index: int | None = Field(None, ge=0, description="open by index when no serial is given")
    roi: ROI = Field(default_factory=ROI)
    exposure_us: float = Field(1000.0, gt=0, le=1_000_000)
    gain_db: float = Field(0.0, ge=-10, le=48)
    bayer: Literal["RGGB", "BGGR", "GRBG", "GBRG"] = "RGGB"
    side: Literal["right", "left"] = "right"

    @model_validator(mode="after")
    def _roi_on_sensor(self):
        r = self.roi
        if self.backend == "sim" and (r.offset_x + r.width > SENSOR_WIDTH or r.offset_y + r.height > SENSOR_HEIGHT):
            raise ValueError(f"roi {r.width}x{r.height} at ({r.offset_x}, {r.offset_y}) does not fit the "
                             f"{SENSOR_WIDTH}x{SENSOR_HEIGHT} sensor")
        return self


class TriggerboxConfig(_Strict):
    port: str = "sim"  # "sim" for the built-in emulator, a serial device path, or "auto" to search
    rate_hz: float = Field(250.0, gt=3.8, le=2000.0)
    connect_timeout_s: float = Field(20.0, gt=0, le=120)


class TrackingParams(_Strict):
    """The tracker's parameters, defaulting to the paper's Section 3.2 values."""
    num_slic: int = Field(15000, gt=0, description="NumSLIC: superpixels for a full frame")
    collision_threshold: float = Field(50.0, gt=0, description="Collision_Threshold (px)")
    start_frame_collision: int = Field(20, ge=0, description="Start_Frame_Collision")
    paw_x_window: int = Field(70, gt=0, description="PawXWindowSize (half width, px)")
    paw_y_window: int = Field(40, gt=0, description="PawYWindowSize (half height, px)")
    weights_front: list[float] = Field(default_factory=lambda: [2, 0, 4, 2, 2, 0, 1, 4])
    weights_hind: list[float] = Field(default_factory=lambda: [2, 0, 4, 1, 2, 0, 2, 4])

    @field_validator("weights_front", "weights_hind")
    @classmethod
    def _eight(cls, v):
        if len(v) != 8:
            raise ValueError(f"needs 8 weights (one per feature of Eq. 3), got {len(v)}")
        if any(w < 0 for w in v):
            raise ValueError("weights must be >= 0")
        return v


def _default_cameras() -> list[CameraConfig]:
    return [CameraConfig(name=n, side=s) for n, s in zip(DEFAULT_CAMERA_NAMES, DEFAULT_CAMERA_SIDES)]


class RigConfig(_Strict):
    rig_name: str = Field("simrig", pattern=r"^[A-Za-z0-9_\-]{1,40}$")
    data_dir: Path = Path("labrig-data")
    operator: str = ""
    triggerbox: TriggerboxConfig = Field(default_factory=TriggerboxConfig)
    cameras: list[CameraConfig] = Field(default_factory=_default_cameras)
    calibration_object: Path | None = None   # Lego object CSV; None -> the shipped simulated one
    calibration: Path | None = None          # calibration dir (DLTcoefs.csv + calibration.json)
    store_raw: StrictBool = False
    tracking: TrackingParams = Field(default_factory=TrackingParams)

    @field_validator("operator")
    @classmethod
    def _printable(cls, v):
        if any(ord(ch) < 32 or 127 <= ord(ch) < 160 for ch in v):
            raise ValueError("contains control characters (terminal escape codes)")
        return v

    @model_validator(mode="after")
    def _cameras_ok(self):
        if not self.cameras:
            raise ValueError("cameras: at least one camera is needed")
        names = [c.name for c in self.cameras]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"cameras: duplicate camera name(s) {sorted(dup)}")
        serials = [c.serial for c in self.cameras if c.serial]
        if len(serials) != len(set(serials)):
            raise ValueError("cameras: two cameras share one serial number")
        period_us = 1e6 / self.triggerbox.rate_hz
        slow = [f"{c.name} ({c.exposure_us:g} us)" for c in self.cameras if c.exposure_us >= period_us]
        if slow:   # a camera still exposing at the next pulse misses it
            raise ValueError(f"cameras: exposure of {', '.join(slow)} is not shorter than the pulse period "
                             f"{period_us:g} us at triggerbox.rate_hz = {self.triggerbox.rate_hz:g}")
        return self

    @property
    def is_simulated(self) -> bool:
        return self.triggerbox.port == "sim" and all(c.backend == "sim" for c in self.cameras)

    @property
    def camera_names(self) -> list[str]:
        return [c.name for c in self.cameras]


def default_config() -> RigConfig:
    """The built-in simulated rig: emulated triggerbox at 250 Hz, four sim cameras."""
    return RigConfig()


def _format_errors(exc: ValidationError, source: str) -> str:
    lines = [f"{source}: {exc.error_count()} problem(s):"]
    for err in exc.errors():
        loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        lines.append(f"  - {loc}: {msg}" + (f" (got {err['input']!r})" if err["type"] != "extra_forbidden"
                                              and not isinstance(err.get("input"), dict) else ""))
    return "\n".join(lines)


def parse_config(data: dict, source: str = "config") -> RigConfig:
    try:
        return RigConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(_format_errors(exc, source)) from exc


def load_config(path: str | Path | None) -> RigConfig:
    """Load and validate rig.toml; None gives the simulated default rig."""
    if path is None:
        return default_config()
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise ConfigError(f"config file not found: {path}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read config file {path}: {exc}") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    cfg = parse_config(data, str(path))
    # Relative paths in the file are relative to the file's folder.
    base = path.parent
    updates = {}
    for key in ("data_dir", "calibration_object", "calibration"):
        v = getattr(cfg, key)
        if v is not None and not Path(v).is_absolute():
            updates[key] = base / v
    return cfg.model_copy(update=updates)


def record_problems(cfg: RigConfig) -> list[str]:
    """What ``labrig record`` would fail on beyond the file's own validity: the data directory
    (creatable and writable), the calibration (present and loadable)."""
    problems = []
    d = Path(cfg.data_dir)
    probe = d
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        problems.append(f"data_dir {d}: {probe} is not a directory, so trials cannot be written there")
    elif not os.access(probe, os.W_OK | os.X_OK):
        problems.append(f"data_dir {d}: {probe} is not writable")
    if cfg.calibration is not None:
        c = Path(cfg.calibration)
        f = c if c.is_file() else c / "calibration.json"
        if not f.exists():
            problems.append(f"calibration {c}: not a calibration directory (no calibration.json)")
        else:
            try:
                json.loads(f.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, ValueError) as exc:
                problems.append(f"calibration {f}: not readable JSON: {exc}")
    return problems


DEFAULT_TOML = """\
# labrig rig config. `labrig config check rig.toml` validates it.
# Pixel convention everywhere: 0-based, origin upper-left, x right, y down.

rig_name = "rig1"            # part of every trial's identity (several rigs can share one store)
data_dir = "labrig-data"     # trials go to DATA/<subject>/<session>/<rig>-<trial>.h5 (relative to this file)
operator = ""
store_raw = false            # also keep the raw Bayer frames in the trial file
# calibration_object = "lego_object.csv"   # Lego object CSV (x,y,z mm); default: the shipped simulated object
# calibration = "calibration/"             # calibration dir written by `labrig calibrate`

[triggerbox]
port = "sim"                 # "sim" = built-in emulator; "/dev/ttyACM0"; "auto" = search USB serial ports
rate_hz = 250.0
connect_timeout_s = 20.0     # Straw Lab firmware needs ~7 s after the reset on open

# One [[cameras]] block per camera, in camera order. Cameras 1,2 see the right side, 3,4 the left.
[[cameras]]
name = "cam1"
backend = "sim"              # "sim" or "ximea" (pip install 'labrig[ximea]')
serial = ""                  # Ximea serial number; empty = open by index
side = "right"
bayer = "RGGB"
exposure_us = 1000.0
gain_db = 0.0
roi = { offset_x = 0, offset_y = 0, width = 2048, height = 700 }

[[cameras]]
name = "cam2"
backend = "sim"
side = "right"

[[cameras]]
name = "cam3"
backend = "sim"
side = "left"

[[cameras]]
name = "cam4"
backend = "sim"
side = "left"

[tracking]                   # the paper's Section 3.2 defaults
num_slic = 15000
collision_threshold = 50.0
start_frame_collision = 20
paw_x_window = 70
paw_y_window = 40
weights_front = [2, 0, 4, 2, 2, 0, 1, 4]
weights_hind = [2, 0, 4, 1, 2, 0, 2, 4]
"""


def set_calibration_in_file(config_path: str | Path, calibration: str | Path) -> None:
    """Write ``calibration = "PATH"`` into a rig.toml (replacing the key, keeping every other line)."""
    path = Path(config_path)
    text = path.read_text() if path.exists() else ""
    line = f'calibration = "{calibration}"'
    head, sep, rest = text.partition("\n[")                  # top-level keys come before any table
    if re.search(r"(?m)^calibration\s*=.*$", head):
        head = re.sub(r"(?m)^calibration\s*=.*$", line.replace("\\", "\\\\"), head)
    else:
        head = head.rstrip("\n") + ("\n" if head.strip() else "") + line + "\n"
    path.write_text(head + sep + rest)
