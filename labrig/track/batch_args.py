"""Command-line options of a batch over a session directory.

Kept apart from labrig.track.batch so that building the ``labrig`` parser imports
nothing heavy (h5py, numpy): ``labrig --help`` stays instant.
"""
from __future__ import annotations

DEFAULT_INIT_PATTERN = "{stem}.init.csv"


def add_batch_arguments(parser) -> None:
    """Options of a batch over a session directory (added to the parser of ``labrig track``)."""
    g = parser.add_argument_group("batch (when the argument is a session directory)")
    g.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    g.add_argument("--dask", action="store_true", help="run on a Dask LocalCluster (pip install 'labrig[dask]')")
    g.add_argument("--scheduler", default=None, metavar="ADDR", help="run on the Dask cluster at ADDR")
    g.add_argument("--init-pattern", default=DEFAULT_INIT_PATTERN,
                   help="init CSV beside each trial, {stem} = trial name without .h5 "
                        f"(default {DEFAULT_INIT_PATTERN}; then init.csv in the trial's directory)")
