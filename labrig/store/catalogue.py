"""The trial catalogue: find the trials under a data directory and describe them.

Layout: ``DATA/<subject>/<session>/<rig>-<trial>.h5``; a ``.h5.partial`` file
is a trial whose writer did not finish (listed as incomplete, frames readable).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from labrig.acquire.summary import ranges
from labrig.errors import TrialFileError
from labrig.store.trial import PARTIAL_SUFFIX, open_trial

COLUMNS = ["subject", "session", "trial", "rig", "date", "frames", "cameras", "calibration",
           "tracking", "problems", "path"]


def find_trials(data_dir: str | Path) -> list[Path]:
    root = Path(data_dir)
    if not root.exists():
        raise TrialFileError(f"data directory {root} does not exist")
    if root.is_file():
        return [root]
    files = list(root.rglob("*.h5")) + list(root.rglob("*.h5" + PARTIAL_SUFFIX))
    return sorted(files)


def trial_row(path: Path) -> dict:
    try:
        r = open_trial(path)
    except TrialFileError as exc:
        return {**{c: "" for c in COLUMNS}, "problems": f"unreadable: {exc}", "path": str(path)}
    try:
        with r:
            return _row(r, path)
    except TrialFileError as exc:   # opens, but a dataset is missing or unreadable: list it, go on
        return {**{c: "" for c in COLUMNS}, "problems": f"damaged: {exc}", "path": str(path)}


def _row(r, path: Path) -> dict:
    problems = []
    if not r.complete:
        problems.append(f"incomplete ({r.reason})")
    missing = {c: int(r.missing(c).sum()) for c in r.camera_names}
    if any(missing.values()):
        problems.append("missing " + ", ".join(f"{c}:{n}" for c, n in missing.items() if n))
    runs = r.tracking_runs()
    return {"subject": r.meta.subject, "session": r.meta.session, "trial": r.meta.trial,
            "rig": r.meta.rig, "date": r.meta.start_time[:19].replace("T", " "), "frames": r.n_frames,
            "cameras": len(r.cameras), "calibration": "yes" if r.calibration is not None else "no",
            "tracking": f"{len(runs)} run(s)" if runs else "untracked",
            "problems": "; ".join(problems), "path": str(path)}


def catalogue(data_dir: str | Path) -> pd.DataFrame:
    return pd.DataFrame([trial_row(p) for p in find_trials(data_dir)], columns=COLUMNS)


def describe(path: str | Path) -> str:
    """A human summary of one trial file (``labrig info``)."""
    r = open_trial(path)
    with r:
        lines = [f"trial      {r.meta.trial_id}", f"file       {r.path}",
                 f"started    {r.meta.start_time}", f"frames     {r.n_frames} at {r.rate_hz:g} Hz "
                 f"({r.n_frames / r.rate_hz:.2f} s)",
                 f"status     {'complete' if r.complete else 'INCOMPLETE: ' + r.reason}"]
        if r.meta.operator or r.meta.note:
            lines.append(f"operator   {r.meta.operator}  note: {r.meta.note}")
        lines.append("cameras:")
        for c in r.cameras:
            miss = r.missing(c.name)
            stored = "+".join(k for k, ok in (("rgb", r.has_rgb(c.name)), ("raw", r.has_raw(c.name))) if ok)
            gap = ""
            if miss.any():
                idx = np.flatnonzero(miss)
                gap = f"; missing pulses {_ranges(idx)}"
            lines.append(f"  {c.name:8s} {c.width}x{c.height} {c.bayer or 'colour':5s} side={c.side:5s} "
                         f"{stored:7s} frames {int((~miss).sum())}/{r.n_frames}{gap}")
        cal = r.calibration
        if cal is None:
            lines.append("calibration none attached")
        else:
            rms = "" if cal.rms is None else " rms " + ", ".join(f"{x:.2f}" for x in cal.rms) + " px"
            lines.append(f"calibration {cal.created} ({cal.source or 'DLT'}){rms}")
        fit = r.clock_fit
        if fit:
            lines.append("clock      " + ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}"
                                                 for k, v in fit.items() if not isinstance(v, (list, dict))))
        runs = r.tracking_runs()
        lines.append(f"tracking   {', '.join(runs) if runs else 'none'}")
        s = r.summary
        if s:
            lines.append("summary    " + ", ".join(f"{k}={v}" for k, v in s.items()
                                                 if not isinstance(v, (list, dict)))[:300])
    return "\n".join(lines)


def _ranges(idx, limit: int = 12) -> str:
    """Missing pulse numbers as compact runs ("0-3, 7"), at most *limit* runs shown."""
    out = ranges(idx).split(",") if len(idx) else []
    s = ", ".join(out[:limit])
    return s + (f" (+{len(out) - limit} more runs)" if len(out) > limit else "")


def format_table(df: pd.DataFrame) -> str:
    """Left-aligned plain-text table (pandas right-aligns text, which makes long
    'problems' cells unreadable)."""
    cols = list(df.columns)
    cells = [[str(c) for c in cols]] + [["" if pd.isna(v) else str(v) for v in row]
                                        for row in df.itertuples(index=False)]
    widths = [max(len(r[i]) for r in cells) for i in range(len(cols))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(r, widths)).rstrip() for r in cells)
