"""A minimal stand-in for TriggerBox that drives fake Ximea devices' GPI inputs from a thread.

Only what the recorder uses: connected, set_rate, rate_hz, pulses(n), stop, query,
sample_clock, clock, first_pulse_count, version, extensions, emulator, close.
``unplug_after=k`` makes the box vanish after k pulses (query raises, pulses stop).
"""
from __future__ import annotations

import threading
import time

from labrig.errors import DeviceDisconnectedError
from labrig.triggerbox.clock import ClockModel


class FakeBox:
    emulator = None
    first_pulse_count = 0.0
    version = 14
    extensions = 1

    def __init__(self, targets, unplug_after: int | None = None, glitch: dict | None = None):
        self.targets, self.unplug_after = list(targets), unplug_after
        self.glitch = glitch or {}        # pulse k -> list of target indices that see a second edge 0.5 ms later
        self.connected, self.rate_hz, self.count = True, 250.0, 0
        self.clock = ClockModel()
        self._thread = None
        self._stop = threading.Event()

    def _check(self):
        if not self.connected:
            raise DeviceDisconnectedError("fake triggerbox unplugged")

    def set_rate(self, hz):
        self._check()
        self.rate_hz = float(hz)
        return self.rate_hz

    def pulses(self, n):
        self._check()
        self.count = 0
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, args=(n,), daemon=True)
        self._thread.start()

    def _run(self, n):
        t0 = time.monotonic()
        for k in range(n):
            if self._stop.is_set():
                return
            if self.unplug_after is not None and k >= self.unplug_after:
                self.connected = False
                return
            t = t0 + k / self.rate_hz          # the edge's true time (what a camera stamps)
            time.sleep(max(0.0, t - time.monotonic()))
            for fn in self.targets:
                fn(t)
            for i in self.glitch.get(k, ()):
                time.sleep(max(0.0, t + 0.0005 - time.monotonic()))
                self.targets[i](t + 0.0005)
            self.count = k + 1

    def reset(self):
        self._check()
        self._stop.set()
        self.count = 0

    def stop(self):
        self._check()
        self._stop.set()

    def query(self):
        self._check()
        t = time.monotonic()
        return t, self.count, 0, t

    def sample_clock(self):
        self._check()
        return False

    def close(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
