"""Read a calibration directory: the RigCalibration stored in CALDIR/calibration.json.

The recorder attaches the rig's calibration to every trial and the tracker
reads it back, so reading it sits in the store, below both; writing one (with
its CSVs and residual report) is labrig.calibrate.report.save_caldir.
"""
from __future__ import annotations

from pathlib import Path

from labrig.errors import CalibrationError
from labrig.geometry.calibration import RigCalibration

CALIBRATION_FILE = "calibration.json"


def load_caldir(caldir: str | Path) -> RigCalibration:
    """The RigCalibration stored in CALDIR/calibration.json (or given that file itself)."""
    p = Path(caldir)
    p = p if p.is_file() else p / CALIBRATION_FILE
    if not p.exists():
        raise CalibrationError(f"{caldir} is not a calibration directory (no calibration.json)")
    return RigCalibration.from_json(p.read_text())

