"""Small fakes shared by the acquisition tests (tiny frame source, manual pulse source, configs)."""
from __future__ import annotations

import numpy as np

from labrig.config import ROI, default_config

W, H = 64, 48


def value(c: int, f: int) -> int:
    """Pixel value of camera c's frame f in TinySource (never 0, so a hole is visible)."""
    return 1 + (f * 7 + c * 31) % 250


class TinySource:
    """Deterministic frames: constant value(c, f), so a frame's pulse can be read back from its pixels."""
    def __init__(self, width: int = W, height: int = H):
        self.width, self.height, self.n_frames = width, height, 10 ** 9
        self.calls = 0

    def render_bayer(self, c: int, f: int) -> np.ndarray:
        self.calls += 1
        return np.full((self.height, self.width), value(c, f), np.uint8)


class ManualPulses:
    """A PulseSource whose edges the test fires by hand (no threads, no timing)."""
    def __init__(self, rate_hz: float = 250.0):
        self.listeners, self.n, self.rate = [], 0, rate_hz

    def add_pulse_listener(self, fn):
        self.listeners.append(fn)

    def remove_pulse_listener(self, fn):
        self.listeners.remove(fn)

    def fire(self, k: int = 1):
        for _ in range(k):
            t = 100.0 + self.n / self.rate
            for fn in list(self.listeners):
                fn(self.n, t)
            self.n += 1


def small_config(tmp_path, n_cams: int = 2, **top):
    cfg = default_config()
    cams = cfg.cameras[:n_cams]
    for c in cams:
        c.roi = ROI(width=W, height=H)
    return cfg.model_copy(update={"data_dir": tmp_path / "data", "cameras": cams, **top})


def frame_values(reader, cam: int) -> np.ndarray:
    """Pixel value at the centre of every stored RGB row of camera *cam* (0 where missing)."""
    miss = reader.missing(cam)
    return np.array([0 if miss[k] else int(reader.rgb(cam, k)[H // 2, W // 2, 1]) for k in range(reader.n_frames)])
