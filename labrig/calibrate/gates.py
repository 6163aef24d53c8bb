"""Quality gates of a camera's calibration: when a fit is not good enough to accept.

Why this module exists: a fit with sigma 18 px and 5 px RMS used to be saved
without a word, and tracking on it then went wrong quietly. Each camera is
judged on the markers used against those the fit predicts inside the image,
its RMS and sigma, the leave-one-out prediction error, and flagged markers.
A camera over MAX_RMS_PX, with fewer than MIN_USED markers, or with a
flagged marker fails (red on screen); a calibration with a failing camera is
accepted only with an explicit override, stored in the calibration
(RigCalibration.override) with the gates themselves.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from labrig.errors import CalibrationError

MAX_RMS_PX = 1.0
MIN_USED = 12


@dataclasses.dataclass
class Gate:
    camera: str
    used: int
    predicted_visible: int
    rms: float
    sigma: float
    loo_px: float                   # RMS of the leave-one-out prediction errors
    flagged: list[int]
    unfound: dict                   # reason -> [1-based marker ids]
    problems: list[str]

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["ok"] = self.ok
        return d

    def line(self) -> str:
        """One line for reports and the screen."""
        s = (f"{self.camera}: {self.used}/{self.predicted_visible} markers, rms {self.rms:.3f} px, "
             f"sigma {self.sigma:.3f} px, loo {self.loo_px:.3f} px")
        return s + ("  OK" if self.ok else "  FAIL: " + "; ".join(self.problems))


def camera_gate(fit, image_size) -> Gate:
    """The gate of one labrig.calibrate.rig.CameraFit."""
    W, H = image_size
    pred = fit.uv + fit.errors
    proj = fit.predicted if fit.predicted is not None else pred
    inside = np.all(np.isfinite(proj), axis=1) & (proj[:, 0] >= 0) & (proj[:, 0] <= W - 1) & \
        (proj[:, 1] >= 0) & (proj[:, 1] <= H - 1)
    used = fit.n_markers
    unfound: dict = {}
    for m, s in enumerate(fit.status):
        if not np.isfinite(fit.uv[m, 0]):
            unfound.setdefault(s, []).append(m + 1)
    visible = int(max(used, np.count_nonzero(inside & ~np.isin(
        np.arange(len(fit.status)), np.array(unfound.get("outside image", []), int) - 1))))
    loo = np.asarray(fit.loo["pred_error"], float)
    loo_rms = float(np.sqrt(np.nanmean(loo ** 2))) if np.isfinite(loo).any() else float("nan")
    problems = []
    if not np.isfinite(fit.rms) or fit.rms > MAX_RMS_PX:
        problems.append(f"rms {fit.rms:.2f} px > {MAX_RMS_PX:g} px")
    if used < MIN_USED:
        problems.append(f"{used} markers used < {MIN_USED}")
    if fit.flagged:
        swaps = fit.loo.get("swaps") or []
        problems.append("leave-one-out flags marker(s) " + ", ".join(map(str, fit.flagged))
                        + (" (labels " + ", ".join(f"{i + 1} and {j + 1}" for i, j in swaps) + " look swapped)"
                           if swaps else " (swapped or wrong label?)"))
    return Gate(fit.name, used, visible, float(fit.rms), float(fit.sigma), loo_rms, list(fit.flagged),
                unfound, problems)


def rig_gates(fits, image_size) -> list[Gate]:
    return [camera_gate(f, image_size) for f in fits]


def check_accept(gates, override: str | None) -> str:
    """The override text to store ("" when every gate passes); raises when a gate fails
    and no override (a reason) is given."""
    bad = [g for g in gates if not g.ok]
    if not bad:
        return ""
    if override and override.strip():
        return override.strip()
    raise CalibrationError("calibration fails its quality gates: " + " | ".join(g.line() for g in bad)
                           + ". Fix the marks, or accept anyway with an override reason (--accept-anyway REASON)")
