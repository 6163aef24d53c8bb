"""labrig.calibrate: DLT calibration of the rig cameras from the Lego marker object.

fit (normalised DLT, refinement,
leave-one-out), markers (ball detection and naming), rig (images -> RigCalibration),
io (coefficient CSVs in both origins, object/points files), anipose (calibration.toml),
report (residual reports, calibration directory), commands (CLI).
The DLT maths and RigCalibration live in labrig.geometry (dlt, calibration).
See README.md in this directory for the workflow and the conventions.
"""
