"""The Calibrate screen's table of each camera's fit: markers used of those predicted visible,
RMS, sigma, the worst markers, the flagged ones and the quality gate (red when it fails)."""
from __future__ import annotations

import numpy as np
from rich.text import Text
from textual.widgets import DataTable

COLUMNS = ("camera", "markers", "rms px", "sigma px", "worst markers (px)", "flagged", "gate")


class ResidualTable(DataTable):
    """One row per camera of a fit (labrig.calibrate CameraFit) and its gate."""

    def on_mount(self) -> None:
        for col in COLUMNS:
            self.add_column(col, key=col)

    def show_fit(self, fits, gates) -> None:
        """Fill the table from [CameraFit] and their [Gate] (same cameras)."""
        self.clear()
        for f in fits:
            res = np.linalg.norm(np.asarray(f.errors, float), axis=1)
            order = [int(i) for i in np.argsort(-np.nan_to_num(res, nan=-1.0))[:3] if np.isfinite(res[i])]
            worst = ", ".join(f"{i + 1}:{res[i]:.2f}" for i in order)
            bad = bool(f.flagged)
            g = next(g for g in gates if g.camera == f.name)
            style = "" if g.ok else "bold red"
            self.add_row(Text(f.name, style), Text(f"{f.n_markers}/{g.predicted_visible}", style),
                         Text(f"{f.rms:.3f}", style), f"{f.sigma:.3f}",
                         Text(worst, "red" if bad else "yellow"),
                         Text(", ".join(map(str, f.flagged)) or "none", style),
                         Text("ok" if g.ok else "; ".join(g.problems), "green" if g.ok else "bold red"), key=f.name)
