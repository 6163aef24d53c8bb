"""Top-level sub-commands: config, info, ls, import, demo (argument parsing only)."""
from __future__ import annotations

import sys
from pathlib import Path

from labrig.errors import ConfigError


def register(sub) -> None:
    p = sub.add_parser("config", help="write or check a rig config (rig.toml)")
    csub = p.add_subparsers(dest="config_cmd", metavar="ACTION", required=True)
    q = csub.add_parser("init", help="write a commented default rig.toml")
    q.add_argument("path", nargs="?", default="rig.toml")
    q.add_argument("--force", action="store_true", help="replace an existing file")
    q.set_defaults(func=_config_init)
    q = csub.add_parser("check", help="validate a rig.toml and report every problem")
    q.add_argument("path", nargs="?", default="rig.toml")
    q.set_defaults(func=_config_check)

    p = sub.add_parser("info", help="print a human summary of a trial file")
    p.add_argument("trial", type=Path)
    p.set_defaults(func=_info)

    p = sub.add_parser("ls", help="list the trials under a data directory")
    p.add_argument("data", nargs="?", type=Path, default=None, help="data directory (default: the config's)")
    p.add_argument("--config", type=Path, default=None)
    p.add_argument("--csv", action="store_true", help="print CSV (for pandas) instead of a table")
    p.set_defaults(func=_ls)

    p = sub.add_parser("import", help="build a trial file from existing videos or image folders")
    p.add_argument("sources", nargs="+", help="one video file or image folder per camera, in camera order")
    p.add_argument("-o", "--out", required=True, type=Path, help="output trial file (.h5)")
    p.add_argument("--bayer", choices=["RGGB", "BGGR", "GRBG", "GBRG"], default=None,
                   help="the frames are raw Bayer mosaics of this pattern")
    p.add_argument("--rate", type=float, default=250.0, help="frame rate in Hz (default 250)")
    p.add_argument("--names", default=None, help="comma-separated camera names (default cam1..camN)")
    p.add_argument("--config", type=Path, default=None, help="take camera names and sides from this rig.toml")
    p.add_argument("--dlt", type=Path, default=None, help="DLT coefficients CSV (11 rows x N cameras)")
    p.add_argument("--dlt-origin", choices=["upper-left", "lower-left"], default=None,
                   help="image origin of the --dlt file (required with --dlt)")
    p.add_argument("--allow-gaps", action="store_true", help="import unequal frame counts, marking gaps")
    p.add_argument("--subject", default="imported")
    p.add_argument("--session", default="imported")
    p.set_defaults(func=_import)

    p = sub.add_parser("demo", help="run the whole job on the simulated rig: simulate, record, calibrate, track")
    p.add_argument("-o", "--out", type=Path, default=Path("labrig-demo"), help="output folder")
    p.add_argument("--frames", type=int, default=250, help="frames per trial (default 250)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--width", type=int, default=2048)
    p.add_argument("--height", type=int, default=700)
    p.set_defaults(func=_demo)


def _config_init(args) -> int:
    from labrig.config import DEFAULT_TOML
    path = Path(args.path)
    if path.exists() and not args.force:
        raise ConfigError(f"{path} exists; use --force to replace it")
    path.write_text(DEFAULT_TOML, encoding="utf-8")
    print(f"wrote {path}")
    return 0


def _config_check(args) -> int:
    from labrig.config import load_config
    cfg = load_config(args.path)
    kind = "simulated rig" if cfg.is_simulated else "hardware rig"
    print(f"{args.path}: OK ({kind} {cfg.rig_name!r}, {len(cfg.cameras)} cameras, "
          f"triggerbox {cfg.triggerbox.port} at {cfg.triggerbox.rate_hz:g} Hz, data in {cfg.data_dir})")
    return 0


def _info(args) -> int:
    from labrig.store.catalogue import describe
    print(describe(args.trial))
    return 0


def _ls(args) -> int:
    from labrig.store.catalogue import catalogue, format_table
    from labrig.config import load_config
    data = args.data or load_config(args.config).data_dir
    df = catalogue(data)
    if args.csv:
        df.to_csv(sys.stdout, index=False)
    elif df.empty:
        print(f"no trials under {data}")
    else:
        print(format_table(df.drop(columns=["path"])))
    return 0


def _import(args) -> int:
    from labrig.store.importer import import_recording
    from labrig.store.trial import TrialMeta
    names = sides = None
    if args.config:
        from labrig.config import load_config
        cfg = load_config(args.config)
        names, sides = cfg.camera_names, [c.side for c in cfg.cameras]
    if args.names:
        names = [n.strip() for n in args.names.split(",")]
    calibration = None
    if args.dlt:
        if not args.dlt_origin:
            raise ConfigError("--dlt needs --dlt-origin upper-left|lower-left (the file's image origin)")
        calibration = _read_dlt_for_import(args, names)
    meta = TrialMeta(subject=args.subject, session=args.session, trial=args.out.stem, rig="import")
    last = [0]

    def progress(done, total):
        pct = int(100 * done / total)
        if pct != last[0]:
            last[0] = pct
            print(f"\rimporting {done}/{total} frames ({pct}%)", end="", file=sys.stderr, flush=True)

    path = import_recording(args.out, args.sources, camera_names=names, sides=sides, bayer=args.bayer,
                            rate_hz=args.rate, meta=meta, allow_gaps=args.allow_gaps,
                            calibration=calibration, progress=progress)
    print(file=sys.stderr)
    from labrig.store.catalogue import describe
    print(describe(path))
    return 0


def _read_dlt_for_import(args, names):
    from labrig.calibrate.io import read_dlt_csv
    from labrig.geometry.calibration import RigCalibration
    from labrig.store.importer import FrameSource
    first = FrameSource(args.sources[0])
    coefs = read_dlt_csv(args.dlt, origin=args.dlt_origin, image_height=first.height)
    n = coefs.shape[0]
    if n != len(args.sources):
        raise ConfigError(f"{args.dlt} has {n} cameras but {len(args.sources)} sources were given")
    return RigCalibration(coefs=coefs, camera_names=names or [f"cam{i + 1}" for i in range(n)],
                          image_size=(first.width, first.height), source=f"imported from {args.dlt}")


def _demo(args) -> int:
    from labrig.demo import run_demo
    return run_demo(args.out, frames=args.frames, seed=args.seed, width=args.width, height=args.height)
