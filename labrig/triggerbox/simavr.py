"""Run the real triggerbox firmware in simavr (tests/harness) and read what it recorded.

Used by the behaviour suite and the benchmark: builds firmware + harness with
make when needed, starts the harness (UART0 on a pty), and parses its records
(D9 edges and UART bytes with their emulated cycle) into the same shapes the
Python emulator exposes: ``edges()`` -> [(t, level)], ``rx_commands(b"S0")``
-> [t], ``packets()`` -> [(t, Packet)]. Emulated time is cycle / 16e6 s.
"""
from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path

from labrig.errors import DeviceError
from labrig.triggerbox import protocol as p

ROOT = Path(__file__).resolve().parents[2]
FIRMWARE_ELF = ROOT / "firmware" / "triggerbox" / "triggerbox.elf"
HARNESS_BIN = ROOT / "tests" / "harness" / "harness"


def build(root: Path = ROOT) -> tuple[Path, Path]:
    """make the firmware ELF and the harness (no-ops when up to date); returns their paths."""
    for d in (root / "firmware", root / "tests" / "harness"):
        res = subprocess.run(["make", "-s", "-C", str(d)], capture_output=True, text=True, timeout=120)
        if res.returncode != 0:
            raise DeviceError(f"building {d} failed:\n{res.stdout}{res.stderr}")
    return root / "firmware" / "triggerbox" / "triggerbox.elf", root / "tests" / "harness" / "harness"


class SimavrHarness:
    """One harness process; ``path`` is its pty."""

    def __init__(self, elf: Path = FIRMWARE_ELF, harness: Path = HARNESS_BIN, *, realtime: bool = False,
                 speed: float = 1.0, startup_timeout: float = 10.0) -> None:
        self._dir = tempfile.TemporaryDirectory(prefix="labrig-simavr-")
        self.record_path = Path(self._dir.name) / "records.txt"
        cmd = ([str(harness), "-u", "-o", str(self.record_path)]
               + (["-r", "-s", repr(float(speed))] if realtime else []) + [str(elf)])
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.path = ""
        deadline = time.monotonic() + startup_timeout
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            if line.startswith("PTY "):
                self.path = line.split()[1]
                break
        if not self.path:
            self.close()
            raise DeviceError(f"simavr harness did not report its pty: {self.proc.stderr.read() if self.proc.stderr else ''}")
        self._offset, self._edges, self._rx, self._tx = 0, [], [], []
        self._rest = ""

    def _parse(self) -> None:
        with open(self.record_path) as fh:
            fh.seek(self._offset)
            text = fh.read()
            self._offset = fh.tell()
        text = self._rest + text
        lines = text.split("\n")
        self._rest = lines.pop()          # a line still being written
        for line in lines:
            f = line.split()
            if not f:
                continue
            if f[0] == "E":
                self._edges.append((int(f[1]) / p.F_CPU, int(f[2]), int(f[3]) * 1e-9))
            elif f[0] == "R":
                self._rx.append((int(f[1]) / p.F_CPU, int(f[2], 16)))
            elif f[0] == "T":
                self._tx.append((int(f[1]) / p.F_CPU, int(f[2], 16)))

    def edges(self) -> list[tuple[float, int]]:
        """D9 edges [(emulated t, level)]."""
        self._parse()
        return [(t, lv) for t, lv, _ in self._edges]

    def edges_host_time(self) -> list[tuple[float, int, float]]:
        """D9 edges [(emulated t, level, host monotonic t when simulated)] (meaningful with realtime=True)."""
        self._parse()
        return list(self._edges)

    def rx_commands(self, cmd: bytes) -> list[float]:
        """Emulated times at which the last byte of each occurrence of ``cmd`` entered the UART."""
        self._parse()
        data = bytes(b for _, b in self._rx)
        out, i = [], data.find(cmd)
        while i >= 0:
            out.append(self._rx[i + len(cmd) - 1][0])
            i = data.find(cmd, i + 1)
        return out

    def packets(self) -> list[tuple[float, p.Packet]]:
        """Packets the firmware sent, with the emulated time of their first byte."""
        self._parse()
        out, i, tx = [], 0, self._tx
        while i + p.PACKET_LEN <= len(tx):
            chunk = bytes(b for _, b in tx[i:i + p.PACKET_LEN])
            try:
                out.append((tx[i][0], p.decode_packet(chunk)))
                i += p.PACKET_LEN
            except Exception:
                i += 1
        return out

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream:
                stream.close()
        self._dir.cleanup()

    def __enter__(self) -> "SimavrHarness":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
