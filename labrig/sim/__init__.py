"""labrig.sim - the simulated treadmill rig (scene, gait, cameras, Lego object, ground truth).

Entry point: ``from labrig.sim.rig import SimRig`` (not imported here: it pulls in OpenCV).
Modules: geometry (cameras, exact DLT, conics) | gait (motion) | mouse (3D primitives) |
scene (projection, painter's order, occlusion, rasteriser) | treadmill (background, belt) |
sensor (Bayer, noise) | lego (calibration object) | truth (GroundTruth, events) |
rig (SimRig) | export + commands (``labrig sim -o DIR``) | docs_images (docs/ pictures).
"""
