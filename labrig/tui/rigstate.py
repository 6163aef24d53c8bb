"""The open rig as the terminal UI holds it: devices from labrig.acquire, a preview, idle live view.

The TUI never opens a device itself: ``open_rig`` (labrig.acquire.rig)
does. Between trials the cameras are software-triggered at display rate
(a few frames per second, so the preview never competes with a
recording) and each frame is offered to labrig.acquire.preview.Preview,
the same slot the recorder fills during a trial. ``pause_live`` stops that
loop and leaves the cameras open, as the recorder needs them.
"""
from __future__ import annotations

import threading

from labrig.errors import LabrigError
from labrig.sim.backend import needs_scene, scene_for_config
from labrig.tui.core import core


def _scene(config):
    """The simulated scene for the config's sim cameras (the TUI injects the simulator), or None."""
    return scene_for_config(config) if needs_scene(config) else None


ACQUIRE_RIG = ("labrig.acquire.rig", "labrig.acquire")


class RigHandle:
    """An open rig (``rig.box``, ``rig.cameras``, ``rig.sim``) plus its preview and idle live view."""

    def __init__(self, rig, preview_hz: float = 2.0) -> None:
        self.rig = rig
        self.box = rig.box
        self.cameras = list(rig.cameras)
        self.sim = getattr(rig, "sim", None)
        Preview = core("labrig.acquire.preview", "Preview", "the live preview")
        self.preview = Preview(len(self.cameras), [c.bayer for c in self.cameras], max_hz=preview_hz)
        self.preview_hz = float(preview_hz)
        self._stop = threading.Event()
        self._idle = threading.Event()
        self._idle.set()
        self.live_error: LabrigError | None = None

    @classmethod
    def open(cls, config, factory=None, **kw) -> "RigHandle":
        open_rig = factory or core(ACQUIRE_RIG, "open_rig", "opening the rig")
        rig = open_rig(config) if factory else open_rig(config, sim_source=_scene(config))
        try:
            rig.box.set_rate(config.triggerbox.rate_hz)     # show the trial rate, not the boot rate
            return cls(rig, **kw)
        except BaseException:
            rig.close()
            raise

    @property
    def live(self) -> bool:
        return not self._idle.is_set()

    def run_live(self) -> None:
        """Blocking loop (run it in a worker): software-trigger every camera at ``preview_hz``."""
        self._stop.clear()
        self._idle.clear()
        cams = [c for c in self.cameras if c.capabilities.software_trigger]
        try:
            for c in cams:
                c.set_trigger("software")
                c.arm()
            while not self._stop.wait(1.0 / self.preview_hz):
                for i, c in enumerate(self.cameras):
                    if c in cams:
                        c.trigger_software()
                        raw, meta = c.get_frame(timeout_s=1.0)
                        self.preview.offer(i, raw, meta, -1)
        except LabrigError as exc:
            self.live_error = exc
            raise
        finally:
            for c in cams:
                if c.state == "armed":
                    c.stop()
                if c.state == "open":
                    c.set_trigger("hardware")
            self._idle.set()

    def grab(self, timeout_s: float = 2.0) -> list:
        """One software-triggered raw frame per camera (e.g. of the calibration object); blocking."""
        self.pause_live()
        frames = []
        for c in self.cameras:
            c.set_trigger("software")
            c.arm()
            try:
                c.trigger_software()
                raw, _meta = c.get_frame(timeout_s=timeout_s)
                frames.append(raw.copy())
            finally:
                c.stop()
                c.set_trigger("hardware")
        return frames

    def pause_live(self, timeout: float = 5.0) -> None:
        """Stop the idle live view and wait until the cameras are disarmed."""
        self._stop.set()
        self._idle.wait(timeout)

    def close(self) -> None:
        self.pause_live()
        self.rig.close()
