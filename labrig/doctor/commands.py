"""``labrig doctor``: check the rig of a config before a session (registered by labrig.cli).

``labrig doctor [--config rig.toml] [--frames 1000] [--write-mb 256] [--json]``
prints one table (check, status, detail, and a fix under every problem).
Exit code 0 when nothing failed (warnings allowed), 1 otherwise.
"""
from __future__ import annotations

import json


def register(subparsers) -> None:
    p = subparsers.add_parser("doctor", help="check the rig before a session: one table, a fix for every problem",
                              description="Triggerbox port, permissions, ModemManager, firmware and clock model, "
                                          "each camera by serial, USB link, driver version, sensor timing at the "
                                          "configured rate and ROI, free disk and the data directory's write speed.")
    p.add_argument("--config", "-c", default=None, help="rig.toml (default: the built-in simulated rig)")
    p.add_argument("--frames", type=int, default=1000, help="trial length for the disk check (default 1000)")
    p.add_argument("--write-mb", type=int, default=256, help="MB written to measure the data directory's speed")
    p.add_argument("--json", action="store_true", help="print the checks as JSON")
    p.set_defaults(func=run_doctor_cmd)


def run_doctor_cmd(args) -> int:
    from labrig.config import default_config, load_config
    from labrig.doctor.report import failed, format_table, run_doctor
    config = load_config(args.config) if args.config else default_config()
    checks = run_doctor(config, frames=args.frames, write_mb=args.write_mb)
    if args.json:
        print(json.dumps([c.to_dict() for c in checks], indent=1))
    else:
        print(format_table(checks))
    return 1 if failed(checks) else 0
