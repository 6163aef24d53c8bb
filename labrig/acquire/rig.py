"""Build the devices of a rig from its config: the triggerbox and one Camera per [[cameras]] entry.

Why it exists: the CLI, the TUI and the benchmark all need "open my rig";
this is the one place that turns a RigConfig into open, configured devices,
including the simulated rig (triggerbox emulator + SimRig cameras) when no
hardware is configured. Ximea cameras are imported only when configured.
"""
from __future__ import annotations

import dataclasses

from labrig.acquire.buffers import BufferPool
from labrig.acquire.camera import ROI, Camera, CameraSettings
from labrig.acquire.recorder import Recorder
from labrig.errors import ConfigError, LabrigError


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


def _sim_source(config, sim_cams, seed: int, scene_frames: int):
    from labrig.sim.rig import SimRig      # imported here: heavy, and only for simulated cameras
    bayers = {c.bayer for c in sim_cams}
    if len(bayers) > 1:
        raise ConfigError(f"simulated cameras must share one Bayer pattern, got {sorted(bayers)}")
    width = max(c.roi.offset_x + c.roi.width for c in sim_cams)
    height = max(c.roi.offset_y + c.roi.height for c in sim_cams)
    return SimRig(seed=seed, n_frames=scene_frames, rate_hz=config.triggerbox.rate_hz, bayer=bayers.pop(),
                  width=width, height=height)


def open_rig(config, *, box=None, sim_source=None, faults: dict | None = None, prerender: int | None = None,
             queue_frames: int | None | str = "auto", seed: int = 0, scene_frames: int = 1000) -> Rig:
    """Open the triggerbox (unless *box* is given) and every camera of *config*, configured from it.

    *faults* maps a camera name to a :class:`SimFaults` (sim cameras only);
    *prerender* makes sim cameras render that many frames at arm() and replay them;
    *queue_frames* is the sim driver queue ("auto": 64 frames when pre-rendered,
    unbounded when rendering live, which is slower than real time).
    """
    if queue_frames == "auto":
        queue_frames = 64 if prerender else None
    from labrig.triggerbox.client import TriggerBox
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
            rig.sim = sim_source if sim_source is not None else _sim_source(config, sim_cams, seed, scene_frames)
        for i, cc in enumerate(config.cameras):
            if cc.backend == "sim":
                from labrig.acquire.backends.sim import SimCamera
                cam = SimCamera(cc.name, i, rig.sim, box.emulator, bayer=cc.bayer, side=cc.side,
                                serial=cc.serial, faults=faults.get(cc.name), prerender=prerender,
                                queue_frames=queue_frames)
            else:
                from labrig.acquire.backends.ximea import XimeaCamera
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
    return rig
