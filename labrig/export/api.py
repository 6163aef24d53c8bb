"""One entry point for every export format: read a run from a trial file, write one format.

Keeps the format modules free of trial-file I/O: they take a TrackingRun
(and a calibration / reader where they need one); this module opens the
trial through labrig.store.trial and picks the run.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from labrig.conventions import PAWS
from labrig.errors import TrackingError, TrialFileError
from labrig.export.dlc import write_dlc
from labrig.export.dltdv import write_dltdv
from labrig.export.gait import STANCE, SWING, write_gait
from labrig.export.overlay import write_overlay
from labrig.export.tidy import write_tidy
from labrig.store.trial import list_tracking_runs, open_trial, read_tracking_run

FORMATS = ("tidy", "dltdv", "dlc", "gait", "video")


def _write_gait_csv(phase_path: Path, xyz: np.ndarray, rate_hz: float) -> Path:
    from labrig.export.gait import stance_phases
    phase = stance_phases(xyz, rate_hz)
    names = {STANCE: "stance", SWING: "swing"}
    with open(phase_path, "w", newline="") as fh:
        fh.write("frame,time_s," + ",".join(PAWS) + "\n")
        for f, row in enumerate(phase):
            fh.write(f"{f},{f / rate_hz:.6f}," + ",".join(names.get(int(v), "unknown") for v in row) + "\n")
    return phase_path


def export_run(run, fmt: str, out_dir: str | Path, *, reader=None, calibration=None, rate_hz: float | None = None,
               source: str = "", camera="montage", frames: slice | None = None, scale: float | None = None,
               fps: float = 25.0, prefix: str = "", progress=None) -> list[Path]:
    """Write *run* in format *fmt* into *out_dir*; returns the files written.

    ``reader`` (an open TrialReader) is needed for ``video``; ``rate_hz`` for
    ``gait``; ``calibration`` for the DLTdv coefficients.
    """
    if fmt not in FORMATS:
        raise TrackingError(f"unknown export format {fmt!r}; expected one of {', '.join(FORMATS)}")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise TrackingError(f"output {out} exists and is not a directory")
    if frames is not None and not len(range(len(run.xy))[frames]):
        raise TrackingError(f"frames {frames.start}:{frames.stop} select no frame of this "
                            f"{len(run.xy)}-frame run")
    if fmt == "tidy":
        return write_tidy(run, out, source=source)
    if fmt == "dltdv":
        return write_dltdv(run, out, calibration=calibration, prefix=prefix, source=source)
    if fmt == "dlc":
        return write_dlc(run, out, source=source)
    if fmt == "gait":
        if rate_hz is None:
            raise TrackingError("the gait diagram needs the frame rate (rate_hz)")
        out.mkdir(parents=True, exist_ok=True)
        png, summary = write_gait(run.xyz, rate_hz, out / "gait.png", frames=frames,
                                  title=f"{source}  ({run.method})" if source else run.method)
        csv = _write_gait_csv(out / "gait.csv", run.xyz, rate_hz)
        text = ["labrig gait diagram", "===================",
                "gait.png: rows FR, HR, FL, HL; blue = stance, red = swing, grey = no 3D position",
                "gait.csv: frame, time_s, then stance|swing|unknown per paw",
                "stance = paw within 3 mm of its lowest level (the belt) and moving backwards (-X) faster",
                "than 20 mm/s (Savitzky-Golay derivative over 7 frames); runs under 3 frames absorbed.", ""]
        for paw, s in summary.items():
            text.append(f"{paw:12s} duty factor {s['duty_factor']:.2f}  strides {s['strides']}  "
                        f"stride period {s['stride_period_s']:.3f} s  3D known {100 * s['known_fraction']:.0f}%")
        if source:
            text.append(f"source: {source}")
        (out / "README.txt").write_text("\n".join(text) + "\n")
        return [png, csv, out / "README.txt"]
    if reader is None:
        raise TrackingError("the overlay video needs the trial's frames (an open trial reader)")
    label = "montage" if camera in (None, "montage") else str(camera)
    path, _ = write_overlay(reader, run, out / f"overlay_{label}.avi", camera=camera, frames=frames,
                            scale=scale, fps=fps, progress=progress)
    return [path]


def export_trial(path: str | Path, fmt: str, out_dir: str | Path, *, run: str | None = None,
                 **options) -> list[Path]:
    """Export tracking run *run* (latest when None) of the trial file at *path*."""
    names = list_tracking_runs(path)
    if not names:
        raise TrialFileError(f"{path} has no tracking runs: track it first (labrig track)")
    name = run or names[-1]
    tracking = read_tracking_run(path, name)
    with open_trial(path) as reader:
        return export_run(tracking, fmt, out_dir, reader=reader, calibration=reader.calibration,
                          rate_hz=reader.rate_hz, source=f"{Path(path).name} {name}", **options)
