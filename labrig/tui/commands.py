"""CLI sub-command ``labrig tui [--config rig.toml]`` (textual is imported only when it runs)."""
from __future__ import annotations

import sys


def register(subparsers) -> None:
    """Add ``labrig tui`` to the labrig parser."""
    p = subparsers.add_parser("tui", help="terminal UI: run the rig, record, calibrate, track, review",
                              description="Terminal UI for the whole rig. Without --config (or with a config "
                                          "whose devices are all 'sim') it uses the simulated rig and says so.")
    p.add_argument("--config", default=None, help="rig.toml (default: the built-in simulated rig)")
    p.add_argument("--data-dir", default=None, help="trial store (default: the config's data_dir)")
    p.add_argument("--no-connect", action="store_true", help="do not open the devices at start")
    p.add_argument("--graphics", action="store_true",
                   help="show frames through the terminal's graphics protocol (Kitty, Sixel) when it has one "
                        "(needs the textual-image package); default: true-colour half blocks")
    p.set_defaults(func=run)


def default_rig_factory(config):
    """open_rig with the simulated scene injected for the config's sim cameras.

    The core does not import the simulator (an import contract); the entry
    points inject it, as ``labrig record`` does. Imported here, not at the top:
    building the ``labrig`` parser must not import the simulator and OpenCV.
    """
    from labrig.acquire.rig import open_rig
    from labrig.sim.backend import needs_scene, scene_for_config
    return open_rig(config, sim_source=scene_for_config(config) if needs_scene(config) else None)


def run(args) -> int:
    from labrig.config import load_config
    config = load_config(args.config)          # ConfigError -> one line from the CLI, before the UI starts
    graphics = None
    if args.graphics:
        from labrig.errors import ConfigError
        from labrig.tui.widgets.graphics import load_graphics
        try:
            graphics = load_graphics()       # asks the terminal now: it cannot once the app runs
        except ImportError as exc:
            raise ConfigError(str(exc)) from exc
        if graphics is None:
            print("labrig tui: this terminal has no graphics protocol; using half blocks", file=sys.stderr)
    from labrig.tui.app import LabrigApp
    app = LabrigApp(config, config_path=args.config, data_dir=args.data_dir, autoconnect=not args.no_connect,
                    graphics=graphics)
    app.run()
    return int(app.return_code or 0)
