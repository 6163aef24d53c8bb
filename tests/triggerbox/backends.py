"""Backends of the triggerbox behaviour suite: Python emulator, real firmware in simavr, real hardware.

Each backend gives a TriggerBox (its port wrapped in a FaultyPort, so every
backend can take injected garbage) and, where observable, what the device did
in its own time base: D9 edges, when commands arrived, when packets left.
"""
from __future__ import annotations

from labrig.triggerbox import protocol as p
from labrig.triggerbox.client import TriggerBox
from labrig.triggerbox.emulator import FirmwareEmulator
from labrig.triggerbox.ports import EmulatorPort, FaultyPort, RealTimeRunner, open_serial

FAST = dict(boot_wait=0.0, poll_interval=0.2, handshake_timeout=5.0, clock_interval=None)


class PythonBackend:
    name = "python"
    observable = True      # edges and command times are visible

    def __init__(self, flavor: str = "labrig", boot_delay: float | None = None, prepare=None, **kw) -> None:
        import time
        self.name = "python" if flavor == "labrig" else f"python-{flavor}"
        self.emulator = FirmwareEmulator(flavor, t0=time.monotonic(), boot_delay=boot_delay)
        self.runner = RealTimeRunner(self.emulator)
        port = FaultyPort(EmulatorPort(self.runner))
        if prepare is not None:
            prepare(port)                  # faults or raw bytes before the host's handshake
        self.box = TriggerBox(port, emulator=self.emulator, on_close=self.runner.close,
                              port_factory=self._replug, **{**FAST, **kw})

    def _replug(self):
        self.runner.reset()               # opening the port resets an Uno
        return FaultyPort(EmulatorPort(self.runner))

    def unplug(self) -> None:
        self.box.port.inner.unplug()

    def edges(self):
        return self.runner.call(lambda e, t: list(e.edges))

    def rx_commands(self, cmd: bytes):
        return self.runner.call(lambda e, t: [tt for tt, c in e.rx_log if c == cmd])

    def packets(self):
        return self.runner.call(lambda e, t: [(tt, p.decode_packet(r)) for tt, r in e.tx_log
                                              if len(r) == p.PACKET_LEN and r[0] in p.HEADERS])

    def host_edges(self):
        """[(device t, level, host t)]: the emulator runs on host time."""
        return [(t, lv, t) for t, lv in self.edges()]

    def close(self) -> None:
        self.box.close()


class SimavrBackend:
    name = "simavr"
    observable = True

    def __init__(self, elf, harness, realtime: bool = False, speed: float = 1.0, prepare=None, **kw) -> None:
        from labrig.triggerbox.simavr import SimavrHarness
        self._args = (elf, harness, realtime, speed)
        self.harness = SimavrHarness(elf, harness, realtime=realtime, speed=speed)
        try:
            port = FaultyPort(open_serial(self.harness.path))
            if prepare is not None:
                prepare(port)
            self.box = TriggerBox(port, port_factory=self._replug, **{**FAST, **kw})
        except Exception:
            self.harness.close()
            raise

    def unplug(self) -> None:
        self.harness.close()              # the pty hangs up, like a pulled cable

    def _replug(self):
        from labrig.triggerbox.simavr import SimavrHarness
        elf, harness, realtime, speed = self._args
        self.harness.close()
        self.harness = SimavrHarness(elf, harness, realtime=realtime, speed=speed)   # a fresh MCU: as after a reset
        return FaultyPort(open_serial(self.harness.path))

    def edges(self):
        return self.harness.edges()

    def rx_commands(self, cmd: bytes):
        return self.harness.rx_commands(cmd)

    def packets(self):
        return self.harness.packets()

    def host_edges(self):
        return self.harness.edges_host_time()

    def close(self) -> None:
        try:
            self.box.close()
        finally:
            self.harness.close()


class HardwareBackend:
    name = "hardware"
    observable = False     # D9 is not visible without a second instrument

    def __init__(self, path: str, **kw) -> None:
        self.box = TriggerBox(FaultyPort(open_serial(path)),
                              **{**FAST, "boot_wait": 2.0, "handshake_timeout": 20.0, **kw})

    def close(self) -> None:
        self.box.close()


def rising_after(edges, t0: float) -> list[float]:
    return [t for t, lv in edges if lv == 1 and t >= t0]


def falling_after(edges, t0: float) -> list[float]:
    return [t for t, lv in edges if lv == 0 and t >= t0]
