"""Exports of a tracking run: tables other tools read, and pictures people look at.

Formats (each module pairs a pure table/array builder with a writer):

* :mod:`labrig.export.tidy`   tracks2d.csv / tracks3d.csv, one row per observation
* :mod:`labrig.export.dltdv`  DLTdv8 xypts / xyzpts / xyzres + DLT coefficients (1-based)
* :mod:`labrig.export.dlc`    DeepLabCut-style table per camera (CSV, HDF5 if PyTables)
* :mod:`labrig.export.gait`   stance/swing gait diagram PNG derived from the 3D tracks
* :mod:`labrig.export.overlay` MJPG video of the frames with the tracked paws drawn on

:func:`export_trial` reads a run from a trial file and writes one format.
"""
from __future__ import annotations

__all__ = ["FORMATS", "export_run", "export_trial"]


def __getattr__(name: str):
    # Lazy (PEP 562): importing labrig.export.commands, which every `labrig`
    # invocation does to build its parser, must not pull in pandas/scipy/cv2.
    if name in __all__:
        from labrig.export import api
        return getattr(api, name)
    raise AttributeError(f"module 'labrig.export' has no attribute {name!r}")
