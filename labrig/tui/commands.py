"""CLI sub-command ``labrig tui [--config rig.toml]`` (textual is imported only when it runs)."""
from __future__ import annotations


def register(subparsers) -> None:
    """Add ``labrig tui`` to the labrig parser."""
    p = subparsers.add_parser("tui", help="terminal UI: run the rig, record, calibrate, track, review",
                              description="Terminal UI for the whole rig. Without --config (or with a config "
                                          "whose devices are all 'sim') it uses the simulated rig and says so.")
    p.add_argument("--config", default=None, help="rig.toml (default: the built-in simulated rig)")
    p.add_argument("--data-dir", default=None, help="trial store (default: the config's data_dir)")
    p.add_argument("--no-connect", action="store_true", help="do not open the devices at start")
    p.set_defaults(func=run)


def run(args) -> int:
    from labrig.config import load_config
    config = load_config(args.config)          # ConfigError -> one line from the CLI, before the UI starts
    from labrig.tui.app import LabrigApp
    app = LabrigApp(config, config_path=args.config, data_dir=args.data_dir, autoconnect=not args.no_connect)
    app.run()
    return int(app.return_code or 0)
