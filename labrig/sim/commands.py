"""CLI sub-commands of labrig.sim (registered by labrig.cli): ``labrig sim -o DIR``."""
from __future__ import annotations


from labrig.conventions import BAYER_PATTERNS
from labrig.errors import ConfigError
from labrig.progress import progress_for


def register(subparsers) -> None:
    """Add this area's sub-commands to the labrig parser."""
    p = subparsers.add_parser(
        "sim", help="write a simulated trial with ground truth and calibration images",
        description="Render a simulated treadmill trial (4 cameras, running mouse, Lego calibration object) "
                    "into DIR: trial.h5, truth.npz, events.csv, calibration/ and optionally image folders "
                    "or videos for `labrig import`.")
    p.add_argument("-o", "--out", required=True, metavar="DIR", help="output folder (created; trial.h5 must not exist)")
    p.add_argument("--seed", type=int, default=0, help="scene seed (default 0); output is deterministic in it")
    p.add_argument("--frames", type=int, default=250,
                   help="frames per camera (default 250 = 1 s at 250 Hz; a real trial is 1000)")
    p.add_argument("--rate", type=float, default=250.0, help="frame rate in Hz (default 250)")
    p.add_argument("--bayer", choices=BAYER_PATTERNS, default="RGGB", help="sensor Bayer pattern (default RGGB)")
    p.add_argument("--noise", type=float, default=2.0, help="sensor read noise, DN sigma (default 2)")
    p.add_argument("--motion-blur", action="store_true", help="average 3 sub-frame renders (3x slower)")
    p.add_argument("--distortion", action="store_true", help="mild radial lens distortion (DLT then approximate)")
    p.add_argument("--store", choices=("raw", "rgb", "both"), default="raw",
                   help="what trial.h5 holds: raw Bayer (default; readers debayer on read), rgb, or both")
    p.add_argument("--no-trial", action="store_true", help="do not write trial.h5")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--images", action="store_true", help="also write per-camera folders of Bayer PNG frames")
    g.add_argument("--video", action="store_true", help="also write per-camera MJPG .avi colour videos")
    p.add_argument("--list-events", action="store_true", help="print every event episode (also in DIR/events.csv)")
    p.set_defaults(func=run_sim)


def run_sim(args) -> int:
    from labrig.sim.export import export_trial
    from labrig.sim.rig import SimRig
    if args.frames < 1:
        raise ConfigError(f"--frames must be >= 1, got {args.frames}")
    rig = SimRig(seed=args.seed, n_frames=args.frames, rate_hz=args.rate, bayer=args.bayer, noise=args.noise,
                 motion_blur=args.motion_blur, distortion=args.distortion)

    progress = progress_for(args, "rendering")

    res = export_trial(rig, args.out, trial=not args.no_trial, store=args.store, images=args.images,
                       video=args.video, progress=progress)
    counts = rig.truth.event_counts()
    print(f"wrote {res['dir']}")
    if "trial" in res:
        print(f"  trial       {res['trial']}")
    print(f"  truth       {res['dir'] / 'truth.npz'}, events.csv, truth_points.csv")
    print(f"  calibration {res['dir'] / 'calibration'} (cam*.png, lego_object.csv, markers.csv, calibration.json)")
    for key in ("images", "video"):
        if key in res:
            print(f"  {key:<11} {', '.join(str(p) for p in res[key])}")
    print("  events      " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    if args.list_events:
        for e in rig.truth.events:
            print(f"{e['frame']:6d} {e['kind']:<18} {e['camera']:<5} {'+'.join(e['paws']):<24} {e['n_frames']} frames")
    return 0
