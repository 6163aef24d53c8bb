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
    i.add_argument("--origin", choices=ORIGINS, required=True)
    i.add_argument("--pixel-base", type=int, default=0, choices=(0, 1))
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
    """u8 image as (H, W) raw/grey or (H, W, 3) RGB numpy array."""
    import cv2
    import numpy as np

    if not path.is_file():
        raise CalibrationError(f"no such image file: {path}")
    if path.suffix.lower() == ".npy":
        try:
            img = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError) as exc:
            raise CalibrationError(f"cannot read image {path}: not a numpy array file ({exc})") from exc
    else:
        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise CalibrationError(f"cannot read image {path}")
        if img.ndim == 3:
            img = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2RGB)
    if img.dtype != np.uint8 or img.ndim not in (2, 3):
        raise CalibrationError(f"{path}: need an 8-bit grey, Bayer or RGB image, got {img.shape} {img.dtype}")
    return img


def _cmd_calibrate(args) -> int:
    from labrig.calibrate.io import read_object_csv, read_points_csv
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
    if args.points is None:
        raise ConfigError("give --points with at least 6 marked markers per camera (camera,marker,x,y)")
    obj = read_object_csv(args.object)
    seeds = read_points_csv(args.points, names, len(obj))
    raw = {n: read_image(p) for n, p in zip(names, paths)}
    src = f"labrig calibrate: object {args.object}; images " + ", ".join(map(str, paths))
    cal, fits, images = calibrate_images(
        raw, obj, seeds, bayer=None if args.bayer == "none" else args.bayer,
        image_size=parse_size(args.size) if args.size else None, detect=not args.no_detect,
        refine=not args.no_refine, snap_px=args.snap_px, source=src)
    save_caldir(args.output, cal, fits, images)
    for f in fits:
        flagged = f", flagged markers {f.flagged}" if f.flagged else ""
        print(f"{f.name}: {f.n_markers} markers, rms {f.rms:.3f} px{flagged}")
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
    from labrig.calibrate.io import read_dlt_csv, read_object_csv, write_dlt_csv
    from labrig.geometry.calibration import RigCalibration

    w, h = parse_size(args.size)
    coefs = read_dlt_csv(args.source, args.origin, h, args.pixel_base)
    names = args.names.split(",") if args.names else [f"cam{i + 1}" for i in range(len(coefs))]
    if len(names) != len(coefs):
        raise ConfigError(f"{len(names)} names for {len(coefs)} cameras in {args.source}")
    obj = read_object_csv(args.object) if args.object else None
    cal = RigCalibration(coefs=coefs, camera_names=names, image_size=(w, h), object_points=obj,
                         source=f"imported from {args.source} ({args.origin} origin, "
                                f"{args.pixel_base}-based pixels)")
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    write_dlt_csv(out / "DLTcoefs.csv", cal.coefs, "upper-left", h, camera_names=names)
    (out / "calibration.json").write_text(cal.to_json())
    print(f"wrote {out}/DLTcoefs.csv (upper-left origin, 0-based) and calibration.json")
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
