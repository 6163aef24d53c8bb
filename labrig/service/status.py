"""What the lab store is doing: one row per trial for `labrig ls`, `--csv` and the TUI's Track screen.

``store_status(DATA)`` reads only files (trials, claims, attempt records), so
it works from any rig or laptop that mounts the store, with no connection to
the worker or the Dask cluster.
"""
from __future__ import annotations

import json
from pathlib import Path

from labrig.errors import LabrigError
from labrig.service.scan import DONE, Classifier, trial_files
from labrig.store.inbox import store_root
from labrig.store.trial import read_run_provenance

STATUS_COLUMNS = ["state", "run_host", "run_labrig_version", "run_method", "run_parameters", "run_template",
                  "run_template_sha256", "run_init", "run_started", "run_stored", "run_track_s", "run_delay_s",
                  "attempts", "last_error"]


def _provenance(path: Path, run: str) -> dict:
    try:
        p = read_run_provenance(path, run)
    except (LabrigError, OSError, ValueError):
        return {}
    return {"run_host": p.get("worker_host", ""), "run_labrig_version": p.get("labrig_version", ""),
            "run_method": p.get("method", ""), "run_parameters": json.dumps(p.get("parameters", {}), sort_keys=True),
            "run_template": p.get("template_file", ""), "run_template_sha256": p.get("template_sha256", ""),
            "run_init": p.get("init_file", ""), "run_started": p.get("started", ""),
            "run_stored": p.get("stored", ""), "run_track_s": p.get("track_s", ""),
            "run_delay_s": p.get("delay_s", "")}


def trial_status(data_dir: str | Path, paths=None, retries: int = 3) -> dict[str, dict]:
    """{trial path: row} for the trials under DATA (or the given ones)."""
    cl = Classifier(data_dir, retries=retries, create=False)
    records = cl.records.all()
    out = {}
    for p in (trial_files(data_dir) if paths is None else [Path(x) for x in paths]):
        if not str(p).endswith(".h5"):
            out[str(p)] = {c: "" for c in STATUS_COLUMNS} | {"state": "recording or incomplete"}
            continue
        st = cl.classify(p, records)
        rec = records.get(st.key, {})
        row = {c: "" for c in STATUS_COLUMNS}
        row.update(state=st.label, attempts=int(rec.get("attempts", 0)) or "",
                   last_error=str(rec.get("last_error", ""))[:300])
        if st.state == DONE:
            row.update(_provenance(p, st.detail))
        out[str(p)] = row
    return out


def store_status(data_dir: str | Path) -> list[dict]:
    """One row per trial under DATA: {"trial": relative path, "path", "state", provenance ...}."""
    root = Path(data_dir)
    rows = []
    for path, row in trial_status(root).items():
        rows.append({"trial": str(Path(path).relative_to(root)), "path": path, **row})
    return rows


def with_status(df, data_dir: str | Path, table: bool = False):
    """The catalogue with the tracking state after 'tracking' (and, unless *table*, the run's provenance)."""
    if df.empty:
        return df.assign(**{c: [] for c in (["state"] if table else STATUS_COLUMNS)})
    root = Path(data_dir)
    status = trial_status(root if root.is_dir() else store_root(root), df["path"].tolist())
    cols = ["state"] if table else STATUS_COLUMNS
    out = df.copy()
    at = list(out.columns).index("tracking") + 1 if "tracking" in out.columns else len(out.columns)
    for i, c in enumerate(cols):
        out.insert(at + i, c, [status.get(p, {}).get(c, "") for p in out["path"]])
    return out
