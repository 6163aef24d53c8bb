"""The doctor's result type, the order of the checks and the table they print as.

Why it exists: a new user's first session fails on a missing permission, a
busy port, a firmware or a slow disk, one at a time. The doctor runs every
check even after a failure, so a broken rig lists all its problems at once,
each with the fix.
"""
from __future__ import annotations

import dataclasses
import logging
from typing import Callable, Literal

logger = logging.getLogger(__name__)

Status = Literal["ok", "warn", "fail", "skip"]


@dataclasses.dataclass
class Check:
    name: str
    status: Status
    detail: str
    fix: str = ""

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def run_doctor(config, *, frames: int = 1000, write_mb: int = 256, box=None, xiapi=None,
               data_dir=None) -> list[Check]:
    """Every check for *config* (a RigConfig); never raises for a problem of the rig (it becomes a row)."""
    from labrig.doctor import devices, host
    out: list[Check] = []

    def run(fn: Callable[[], list[Check]], what: str) -> None:
        try:
            out.extend(fn())
        except Exception as exc:           # a check that crashes is itself a finding, not a traceback
            logger.exception("doctor check %s crashed", what)
            out.append(Check(what, "fail", f"the check itself failed: {exc!r}", "report this as a labrig bug"))
    port = config.triggerbox.port
    run(lambda: host.check_port(port), "triggerbox port")
    run(lambda: host.check_permissions(port), "permissions")
    run(lambda: host.check_modemmanager(port), "ModemManager")
    run(lambda: devices.check_triggerbox(config, box), "triggerbox")
    run(lambda: devices.check_cameras(config, xiapi), "cameras")
    ddir = data_dir if data_dir is not None else config.data_dir
    run(lambda: host.check_disk(config, ddir, frames), "disk")
    run(lambda: host.check_write_speed(config, ddir, write_mb), "write speed")
    run(lambda: host.check_frame_spool(config), "frame spool")
    return out


def failed(checks: list[Check]) -> list[Check]:
    return [c for c in checks if c.status == "fail"]


def format_table(checks: list[Check], width: int = 100) -> str:
    """A plain-text table: check | status | detail, and a fix line under every problem."""
    name_w = max([len("check")] + [len(c.name) for c in checks])
    lines = [f"{'check'.ljust(name_w)}  status  detail", f"{'-' * name_w}  ------  {'-' * 40}"]
    for c in checks:
        lines.append(f"{c.name.ljust(name_w)}  {c.status.upper().ljust(6)}  {c.detail}")
        if c.fix and c.status in ("fail", "warn"):
            lines.append(f"{' ' * name_w}  {'':6}  fix: {c.fix}")
    bad = failed(checks)
    warn = [c for c in checks if c.status == "warn"]
    lines.append("")
    lines.append(f"{len(bad)} problem(s), {len(warn)} warning(s)" if bad or warn else "all checks passed")
    return "\n".join(lines)
