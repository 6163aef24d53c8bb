"""CLI sub-commands of labrig.calibrate (registered by labrig.cli).

  labrig calibrate --object OBJ.csv --image cam1=IMG1 ... --points POINTS.csv -o CALDIR
  labrig calibrate convert SRC -o OUT.csv --to-origin lower-left [--origin upper-left --height 700]
  labrig calibrate import DLT.csv --origin lower-left --size 2048x700 [--names cam1,...] -o CALDIR
  labrig calibrate export-anipose CALDIR -o calibration.toml
  labrig calibrate attach TRIAL.h5 CALDIR

Argument parsing and file reading only; the work is in labrig.calibrate.rig.
"""
from __future__ import annotations

from pathlib import Path

from labrig.conventions import BAYER_PATTERNS
from labrig.errors import CalibrationError, ConfigError

# The argument parser is built on every `labrig` invocation, so this module
# imports nothing heavy at top level (OpenCV, numpy, scipy via calibrate.io):
# the command functions import what they use. Same tuple as labrig.calibrate.io.ORIGINS
# (a test keeps them equal).
ORIGINS = ("upper-left", "lower-left")
CONVENTION_NAMES = ("labrig", "dltdv8", "dltdv7", "argus", "paper")   # = labrig.calibrate.io.CONVENTIONS keys


def register(subparsers) -> None:
    """Add this area's sub-commands to the labrig parser."""
    p = subparsers.add_parser(
        "calibrate", help="DLT calibration from the Lego object (and convert/import/export/attach)",
        description="Calibrate the cameras from images of the marker object. Give at least 6 marked "
                    "markers per camera in --points (camera,marker,x,y; 1-based marker ids, 0-based "
                    "upper-left pixels); the other balls are detected and named automatically.")
    p.add_argument("--object", type=Path, help="object file: header row, then x,y,z mm per marker")
    p.add_argument("--image", action="append", default=[], metavar="CAM=IMG",
                   help="calibration image of a camera (PNG/TIFF/.npy; Bayer raw or RGB); repeat per camera")
    p.add_argument("--points", type=Path, help="marked markers CSV camera,marker,x,y")
    p.add_argument("--bayer", default="RGGB", choices=[*BAYER_PATTERNS, "none"],
                   help="Bayer pattern of single-channel images (default RGGB; 'none' = grey)")
    p.add_argument("--size", help="expected image size WxH (default: the first image's)")
    p.add_argument("--no-detect", action="store_true", help="manual marking: use --points as they are")
    p.add_argument("--no-refine", action="store_true", help="linear DLT only (no reprojection refinement)")
    p.add_argument("--snap-px", type=float, default=10.0, help="max distance to snap to a detected ball")
    p.add_argument("-o", "--output", type=Path, help="calibration directory to write")
    p.add_argument("--force", action="store_true", help="overwrite an existing calibration directory")
    p.add_argument("--no-distortion", action="store_true",
                   help="plain 11-parameter DLT only (default: lens distortion when it lowers the leave-one-out error)")
    p.add_argument("--accept-anyway", metavar="REASON", default=None,
                   help="accept a calibration that fails its quality gates; the reason is stored in it")
    p.set_defaults(func=_cmd_calibrate)
    sub = p.add_subparsers(dest="calib_command", metavar="ACTION")

    c = sub.add_parser("convert", help="rewrite DLT coefficients in another origin / pixel base")
    c.add_argument("source", type=Path, help="DLT CSV (needs --origin) or calibration directory")
    c.add_argument("--origin", choices=ORIGINS, help="origin of a source CSV")
    c.add_argument("--pixel-base", type=int, default=0, choices=(0, 1), help="pixel base of a source CSV")
    c.add_argument("--to-origin", choices=ORIGINS, required=True)
    c.add_argument("--to-pixel-base", type=int, default=0, choices=(0, 1),
                   help="1 for MATLAB tools that number pixels from 1")
    c.add_argument("--height", type=float, help="image height in px (needed to change origin from a CSV)")
    c.add_argument("-o", "--output", type=Path, required=True)
    c.set_defaults(func=_cmd_convert)

    i = sub.add_parser("import", help="make a calibration directory from another tool's DLT CSV")
    i.add_argument("source", type=Path)
    i.add_argument("--origin", choices=ORIGINS, help="image origin of the CSV (or give --convention)")
    i.add_argument("--pixel-base", type=int, default=0, choices=(0, 1))
    i.add_argument("--convention", choices=CONVENTION_NAMES,
                   help="named pixel convention instead of --origin/--pixel-base: labrig, dltdv8 (x+1, y+1), "
                        "dltdv7 (x+1, H-y), argus (x, H-y), paper (x, H-y)")
    i.add_argument("--mirror", default=None, metavar="CAMS",
                   help="cameras whose images are mirrored relative to the coefficients (mirror views), e.g. "
                        "cam3,cam4: their coefficients are converted to the images as stored (u' = W-1-u)")
    i.add_argument("--size", required=True, help="image size WxH, e.g. 2048x700")
    i.add_argument("--names", help="comma-separated camera names (default cam1..camN)")
    i.add_argument("--object", type=Path, help="object file the coefficients were made with (optional)")
    i.add_argument("-o", "--output", type=Path, required=True)
    i.set_defaults(func=_cmd_import)

    e = sub.add_parser("export-anipose", help="write an anipose calibration.toml (DLT -> K, R, t)")
    e.add_argument("caldir", type=Path)
    e.add_argument("-o", "--output", type=Path, required=True)
    e.set_defaults(func=_cmd_anipose)

    a = sub.add_parser("attach", help="attach or replace the calibration of an existing trial file")
    a.add_argument("trial", type=Path)
    a.add_argument("caldir", type=Path)
    a.set_defaults(func=_cmd_attach)


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ConfigError(f"image size must be WxH (e.g. 2048x700), got {text!r}") from None
    if w <= 0 or h <= 0:
        raise ConfigError(f"image size must be positive, got {text!r}")
    return w, h


def read_image(path: Path):
    """u8 image as (H, W) raw/grey or (H, W, 3) RGB numpy array (labrig.calibrate.io.read_image)."""
    from labrig.calibrate.io import read_image as read   # heavy (cv2): only when a handler runs
    return read(path)


def _cmd_calibrate(args) -> int:
    from labrig.calibrate.gates import check_accept, rig_gates
    from labrig.calibrate.io import read_object_file, read_points_csv
    from labrig.calibrate.report import save_caldir
    from labrig.calibrate.rig import calibrate_images

    if args.object is None or args.output is None or not args.image:
        raise ConfigError("labrig calibrate needs --object, at least one --image CAM=IMG and -o CALDIR")
    names, paths = [], []
    for spec in args.image:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            raise ConfigError(f"--image takes CAM=IMAGE, got {spec!r}")
        if name in names:
            raise ConfigError(f"camera {name} given twice in --image")
        names.append(name)
        paths.append(Path(path))
    if not (args.snap_px > 0):
        raise ConfigError(f"the snap distance must be a positive number of pixels, got {args.snap_px!r}")
    if args.points is None:
        raise ConfigError("give --points with at least 6 marked markers per camera (camera,marker,x,y)")
    if (args.output / "calibration.json").exists() and not args.force:
        raise ConfigError(f"{args.output} already holds a calibration; choose another directory or "
                               "overwrite it with --force")
    obj, diameter = read_object_file(args.object)
    seeds = read_points_csv(args.points, names, len(obj))
    raw = {n: read_image(p) for n, p in zip(names, paths)}
    src = f"labrig calibrate: object {args.object}; images " + ", ".join(map(str, paths))
    cal, fits, images = calibrate_images(
        raw, obj, seeds, bayer=None if args.bayer == "none" else args.bayer,
        image_size=parse_size(args.size) if args.size else None, detect=not args.no_detect,
        refine=not args.no_refine, snap_px=args.snap_px, source=src, ball_diameter=diameter,
        distortion=not args.no_distortion)
    gates = rig_gates(fits, cal.image_size)
    for f in fits:
        flagged = f", flagged markers {f.flagged}" if f.flagged else ""
        print(f"{f.name}: {f.n_markers} markers, rms {f.rms:.3f} px{flagged}")
    for g in gates:
        print("  " + g.line())
    try:
        cal.override = check_accept(gates, args.accept_anyway)
    except CalibrationError:
        save_caldir(args.output, cal, fits, images, force=args.force, report_only=True)
        print(f"NOT accepted: report in {args.output}/report.txt")
        raise
    save_caldir(args.output, cal, fits, images, force=args.force)
    print(f"wrote {args.output}/DLTcoefs.csv (upper-left origin, 0-based), calibration.json, report.txt")
    return 0


def _load_source(args):
    from labrig.calibrate.io import read_dlt_csv
    from labrig.calibrate.report import load_caldir

    if args.source.is_dir():
        cal = load_caldir(args.source)
        return cal.coefs, float(cal.image_size[1]), cal.camera_names
    if args.origin is None:
        raise ConfigError(f"{args.source}: say which origin the CSV uses (--origin upper-left|lower-left)")
    return read_dlt_csv(args.source, args.origin, args.height, args.pixel_base), args.height, None


def _cmd_convert(args) -> int:
    from labrig.calibrate.io import write_dlt_csv

    coefs, height, names = _load_source(args)
    write_dlt_csv(args.output, coefs, args.to_origin, height, args.to_pixel_base, camera_names=names)
    print(f"wrote {args.output} ({args.to_origin} origin, {args.to_pixel_base}-based pixels"
          + (f", v = {height:g} - y" if args.to_origin == "lower-left" else "") + ")")
    return 0


def _cmd_import(args) -> int:
    from labrig.calibrate.io import apply_mirror, convention, read_dlt_csv, read_object_csv, write_dlt_csv
    from labrig.geometry.calibration import RigCalibration

    w, h = parse_size(args.size)
    if args.convention:
        if args.origin:
            raise ConfigError("give --convention or --origin/--pixel-base, not both")
        origin, base, v_base = convention(args.convention)
    elif args.origin:
        origin, base, v_base = args.origin, args.pixel_base, args.pixel_base
    else:
        raise ConfigError("say which convention the CSV uses: --origin upper-left|lower-left or --convention NAME")
    coefs = read_dlt_csv(args.source, origin, h, base, v_base)
    names = args.names.split(",") if args.names else [f"cam{i + 1}" for i in range(len(coefs))]
    if len(names) != len(coefs):
        raise ConfigError(f"{len(names)} names for {len(coefs)} cameras in {args.source}")
    mirror = [m for m in (args.mirror or "").split(",") if m.strip()]
    coefs = apply_mirror(coefs, names, mirror, w)
    obj = read_object_csv(args.object) if args.object else None
    how = f"{args.convention} convention" if args.convention else f"{origin} origin, {base}-based pixels"
    cal = RigCalibration(coefs=coefs, camera_names=names, image_size=(w, h), object_points=obj,
                         source=f"imported from {args.source} ({how}"
                                + (f"; mirrored u' = W-1-u for {', '.join(mirror)}" if mirror else "") + ")")
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    write_dlt_csv(out / "DLTcoefs.csv", cal.coefs, "upper-left", h, camera_names=names)
    (out / "calibration.json").write_text(cal.to_json())
    print(f"wrote {out}/DLTcoefs.csv (upper-left origin, 0-based) and calibration.json"
          + (f"; {', '.join(mirror)} mirrored" if mirror else ""))
    return 0


def _cmd_anipose(args) -> int:
    from labrig.calibrate.anipose import anipose_export_error, write_anipose_toml
    from labrig.calibrate.report import load_caldir

    cal = load_caldir(args.caldir)
    write_anipose_toml(args.output, cal)
    err = anipose_export_error(cal)
    print(f"wrote {args.output}; pinhole vs DLT (skew dropped) max difference per camera: "
          + ", ".join(f"{n} {e:.3f} px" for n, e in zip(cal.camera_names, err)))
    return 0


def _cmd_attach(args) -> int:
    from labrig.calibrate.report import load_caldir
    from labrig.store.trial import attach_calibration

    attach_calibration(args.trial, load_caldir(args.caldir))
    print(f"attached {args.caldir} to {args.trial}")
    return 0
