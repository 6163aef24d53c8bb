"""labrig.geometry: camera geometry, pure numpy and no I/O.

dlt (the DLT maths: project, reconstruct, decompose) and calibration
(RigCalibration: a rig's DLT coefficients, camera names and image size, as data).
"""
