"""The one error family of labrig.

Every error a user can cause or meet (bad config, device trouble, a corrupt
file, a degenerate calibration) is a subclass of :class:`LabrigError`, so the
CLI and the TUI can catch one class and show its message instead of a
traceback. Each class says when it is raised. Chain causes with
``raise ... from exc``; never swallow an exception.
"""
from __future__ import annotations


class LabrigError(Exception):
    """Base of every error labrig raises on purpose."""


class ConfigError(LabrigError):
    """The rig config (rig.toml) or a command-line option is invalid."""


class DeviceError(LabrigError):
    """A device (triggerbox, camera) failed, timed out or is unreachable."""


class DeviceNotFoundError(DeviceError):
    """No device matches the given port, serial number or index."""


class DeviceDisconnectedError(DeviceError):
    """A device that was open went away (unplugged, reset, driver gone)."""


class DeviceTimeoutError(DeviceError):
    """A device did not answer or deliver within its timeout."""


class ProtocolError(DeviceError):
    """A device sent bytes that do not follow its protocol."""


class VendorSDKMissingError(DeviceError):
    """A vendor SDK (e.g. xiapipy / libm3api) needed by a backend is not installed."""


class TrialFileError(LabrigError):
    """A trial file is missing, corrupt, foreign, incomplete or would be overwritten."""


class DiskSpaceError(LabrigError):
    """Not enough free disk space for a trial, or the disk filled during one."""


class CalibrationError(LabrigError):
    """A calibration cannot be computed or used (too few, coplanar, NaN points...)."""


class TrackingError(LabrigError):
    """Tracking cannot start or continue (no calibration, bad init file...)."""


class ImportDataError(LabrigError):
    """Existing recordings given to ``labrig import`` cannot be read or matched."""


class RecordingError(LabrigError):
    """A recording could not start, or ended early (the reason is in the message)."""
