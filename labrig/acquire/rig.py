"""Build the devices of a rig from its config: the triggerbox and one Camera per [[cameras]] entry.

Why it exists: the CLI, the TUI and the benchmark all need "open my rig";
this is the one place that turns a RigConfig into open, configured devices,
including simulated cameras (triggerbox emulator + a scene the caller injects,
see labrig.sim.backend). The Ximea SDK (xiapipy) loads only when a Ximea camera opens.
"""
from __future__ import annotations

import logging
import dataclasses

from labrig.acquire.backends.sim import SimCamera
from labrig.acquire.backends.ximea import XimeaCamera  # xiapipy itself loads when a Ximea camera opens
from labrig.acquire.buffers import BufferPool
from labrig.acquire.camera import ROI, Camera, CameraSettings
from labrig.acquire.recorder import Recorder
from labrig.errors import ConfigError, LabrigError
from labrig.triggerbox.client import TriggerBox

logger = logging.getLogger(__name__)


@dataclasses.dataclass
class Rig:
    config: object
    box: object
    cameras: list[Camera]
    sim: object | None = None       # the SimRig behind sim cameras, if any
    pool: BufferPool = dataclasses.field(default_factory=BufferPool)   # trial buffers, kept between trials

    def recorder(self, **kw) -> Recorder:
        kw.setdefault("pool", self.pool)
        return Recorder(self.config, self.box, self.cameras, **kw)

    def close(self) -> None:
        for c in self.cameras:
            try:
                c.close()
            except LabrigError:
                pass
        self.pool.release()
        if self.box is not None:
            self.box.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def open_rig(config, *, box=None, sim_source=None, faults: dict | None = None, prerender: int | None = None,
             queue_frames: int | None | str = "auto") -> Rig:
    """Open the triggerbox (unless *box* is given) and every camera of *config*, configured from it.

    *sim_source* is the scene that simulated cameras film (a FrameSource, e.g.
    ``labrig.sim.backend.scene_for_config(config)``); it is required when the
    config has sim cameras: the core does not import the simulator, the caller injects it.

    *faults* maps a camera name to a :class:`SimFaults` (sim cameras only);
    *prerender* makes sim cameras render that many frames at arm() and replay them;
    *queue_frames* is the sim driver queue ("auto": 64 frames when pre-rendered,
    unbounded when rendering live, which is slower than real time).
    """
    if queue_frames == "auto":
        queue_frames = 64 if prerender else None
    faults = faults or {}
    own_box = box is None
    if own_box:
        port = config.triggerbox.port
        kw = {} if port == "sim" else {"handshake_timeout": config.triggerbox.connect_timeout_s}
        box = TriggerBox.open(None if port == "auto" else port, **kw)
    cameras: list[Camera] = []
    rig = Rig(config, box, cameras)
    try:
        sim_cams = [c for c in config.cameras if c.backend == "sim"]
        if sim_cams:
            if box.emulator is None:
                raise ConfigError("simulated cameras need the simulated triggerbox (triggerbox.port = \"sim\")")
            if sim_source is None:
                raise ConfigError("simulated cameras need a simulated scene: pass sim_source="
                                  "labrig.sim.backend.scene_for_config(config) to open_rig")
            rig.sim = sim_source
        for i, cc in enumerate(config.cameras):
            if cc.backend == "sim":
                cam = SimCamera(cc.name, i, rig.sim, box.emulator, bayer=cc.bayer, side=cc.side,
                                serial=cc.serial, faults=faults.get(cc.name), prerender=prerender,
                                queue_frames=queue_frames)
            else:
                cam = XimeaCamera(cc.name, serial=cc.serial, index=cc.index, bayer=cc.bayer, side=cc.side)
            cameras.append(cam)
            cam.open()
            r = cc.roi
            cam.configure(CameraSettings(ROI(r.offset_x, r.offset_y, r.width, r.height), cc.exposure_us, cc.gain_db))
    except BaseException:
        for c in cameras:
            c.close()
        if own_box:
            box.close()
        raise
    logger.info("rig %s open: %d cameras (%s)", getattr(config, "rig_name", ""), len(cameras),
                ", ".join(f"{c.name}:{cc.backend}" for c, cc in zip(cameras, config.cameras)))
    return rig
