"""labrig.acquire: cameras (sim, ximea), the trial recorder and the live preview.

Public API (see docs/architecture.md, "Acquisition"):
``open_rig(config) -> Rig`` (box + cameras), ``Rig.recorder() -> Recorder``,
``Recorder.record(meta, n_frames, progress=, cancel=) -> TrialSummary``,
``Preview``, ``Camera`` / ``Capabilities`` / ``FrameMeta``.
Debayering is labrig.bayer (below every layer).
"""
_EXPORTS = {
    "ROI": "camera", "Camera": "camera", "CameraSettings": "camera", "Capabilities": "camera",
    "FrameMeta": "camera", "Preview": "preview", "Progress": "capture",
    "Recorder": "recorder", "Rig": "rig", "open_rig": "rig", "CameraSummary": "summary",
    "TrialSummary": "summary",
}
__all__ = list(_EXPORTS)


def __getattr__(name: str):
    # Lazy (PEP 562): importing labrig.acquire.commands, which every `labrig`
    # invocation does to build its parser, must not pull in OpenCV and h5py.
    if name in _EXPORTS:
        import importlib
        return getattr(importlib.import_module(f"labrig.acquire.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'labrig.acquire' has no attribute {name!r}")
