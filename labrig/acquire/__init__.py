"""labrig.acquire: cameras (sim, ximea), debayer, the trial recorder and the live preview.

Public API (see docs/architecture.md, "Acquisition"):
``open_rig(config) -> Rig`` (box + cameras), ``Rig.recorder() -> Recorder``,
``Recorder.record(meta, n_frames, progress=, cancel=) -> TrialSummary``,
``Preview``, ``debayer(raw, pattern)``, ``Camera`` / ``Capabilities`` / ``FrameMeta``.
"""
from labrig.acquire.camera import ROI, Camera, CameraSettings, Capabilities, FrameMeta
from labrig.acquire.debayer import debayer
from labrig.acquire.preview import Preview
from labrig.acquire.recorder import Progress, Recorder
from labrig.acquire.rig import Rig, open_rig
from labrig.acquire.summary import CameraSummary, TrialSummary

__all__ = ["ROI", "Camera", "CameraSettings", "Capabilities", "FrameMeta", "debayer", "Preview", "Progress",
           "Recorder", "Rig", "open_rig", "CameraSummary", "TrialSummary"]
