"""Triggerbox figures: pulse-frequency error, clock-model prediction error, command round trip.

- Pulse-frequency error: the real firmware in simavr (tests/harness), rates
  25/100/250/500 Hz measured from D9 edges in emulated time (cycle-exact), as
  the worst |measured - asked| / asked. Baseline: the Straw Lab host's rate
  formula base/ICR1 (ignoring the +1 tick), computed for the same settings.
- Clock-model prediction error: host time predicted for every pulse by the
  ClockModel (P query every 0.1 s) minus the host time the pulse happened;
  Python emulator in real time, and simavr throttled to real time (its own
  timing jitter on this shared machine is reported beside it).
- Command round trip: P query -> reply, median and p99, for the in-process
  emulator, the emulator behind a pty, and the firmware in simavr behind a pty.
- Host stop of an unmodified Straw Lab v14 box (emulator, Straw Lab flavour):
  extra pulses after N over repeated 250 Hz trials (S2 timed from the box's
  count); baseline: a naive host that polls the count and sends S2 when it
  reaches N.
"""
from __future__ import annotations

import shutil
import time

import numpy as np

from labrig.triggerbox import protocol as p
from labrig.triggerbox.client import TriggerBox
from labrig.triggerbox.ports import PtyEmulator, open_serial

FAST = dict(boot_wait=0.0, poll_interval=0.2, clock_interval=None)


def _row(name, value, unit, baseline="", note=""):
    return {"benchmark": name, "value": float(value), "unit": unit, "baseline": baseline, "note": note}


def _have_simavr() -> bool:
    return all(shutil.which(t) for t in ("avr-gcc", "simavr", "gcc", "make"))


def _rtt(box, n: int) -> np.ndarray:
    out = []
    for _ in range(n):
        s, _, _, r = box.query()
        out.append(r - s)
    return np.array(out)


def _clock_error(box, host_edges, s1_time, seconds: float):
    box.set_rate(250)
    box.synchronize()
    for _ in range(int(seconds / 0.1)):
        time.sleep(0.1)
        box.sample_clock()
    host = np.array(host_edges(s1_time()))
    idx = np.arange(len(host))
    err = np.abs(box.clock.pulse_to_time(idx) - host)
    g, o = np.polyfit(idx, host, 1)
    jitter = np.abs(g * idx + o - host)
    return err, jitter, box.clock


def _frequency_rows(h_cls, elf, harness):
    worst, worst_strawlab = 0.0, 0.0
    with h_cls(elf, harness) as h:
        with TriggerBox(open_serial(h.path), **FAST) as box:
            for hz in (25, 100, 250, 500):
                actual = box.set_rate(hz)
                n_s0 = len(h.rx_commands(b"S0"))
                box.synchronize()
                deadline = time.monotonic() + 5
                while len(h.rx_commands(b"S0")) <= n_s0 and time.monotonic() < deadline:
                    time.sleep(0.01)
                s0 = h.rx_commands(b"S0")[-1]
                while time.monotonic() < deadline:
                    r = [t for t, lv in h.edges() if lv == 1 and t > s0]
                    if len(r) >= 21:
                        break
                    time.sleep(0.02)
                box.stop()
                measured = (len(r) - 1) / (r[-1] - r[0])
                worst = max(worst, abs(measured - hz) / hz)
                pre, icr1, _ = p.choose_timer(hz)
                worst_strawlab = max(worst_strawlab, abs(p.F_CPU / pre / (icr1 + 1) - p.F_CPU / pre / icr1) / hz)
    return [_row("triggerbox pulse-frequency error (simavr, 25-500 Hz)", worst * 1e6, "ppm",
                 f"{worst_strawlab * 1e6:.1f} ppm (base/ICR1 formula)",
                 "worst over 25/100/250/500 Hz, 20 periods from D9 edges in emulated time")]


def _naive_stop(box, target: int) -> None:
    while box.query()[1] < target:
        time.sleep(0.002)
    box.stop()


def _host_stop_rows(trials: int, n: int = 100) -> list[dict]:
    extra = {"timed": [], "naive": []}
    with TriggerBox.open("sim", flavor="strawlab", boot_delay=0.0, clock_interval=None) as box:
        box.set_rate(250)
        target = n + int(box.first_pulse_count)
        for _ in range(trials):
            box.pulses(n, wait=True, timeout=5.0)
            time.sleep(0.02)
            extra["timed"].append(box.query()[1] - target)
            box.reset()
            box.query()
            box.start()
            _naive_stop(box, target)
            time.sleep(0.02)
            extra["naive"].append(box.query()[1] - target)
    t, nv = np.array(extra["timed"]), np.array(extra["naive"])
    return [_row(f"Straw Lab v14 box, host-timed S2 after {n} pulses at 250 Hz: extra pulses", t.mean(), "per trial",
                 f"naive poll-then-S2: mean {nv.mean():.2f}, max {nv.max()}",
                 f"max {t.max()} over {trials} trials (emulator, Straw Lab flavour); kept out of every camera's rows")]


def run(quick: bool) -> list[dict]:
    rows = []
    seconds = 2.0 if quick else 8.0
    n_rtt = 50 if quick else 300

    # in-process emulator in real time
    with TriggerBox.open("sim", clock_interval=None) as box:
        rtt = _rtt(box, n_rtt)
        rows.append(_row("triggerbox round trip (in-process emulator)", np.median(rtt) * 1e3, "ms", "",
                         f"p99 {np.percentile(rtt, 99) * 1e3:.3f} ms; models 115200-baud byte times"))
        edges = []
        box.emulator.add_pulse_listener(lambda i, t: edges.append(t))
        start = {}
        box.emulator.add_pulse_listener(lambda i, t: start.setdefault("t", t) if i == 0 else None)
        err, _, clock = _clock_error(box, lambda s1: [t for t in edges if t >= start["t"]], lambda: 0.0, seconds)
        rows.append(_row("triggerbox clock prediction error median (python emulator)", np.median(err) * 1e3, "ms",
                         "", f"max {err.max() * 1e3:.3f} ms over {len(err)} pulses, {clock.n_samples} samples, "
                         f"fit rms {clock.residual * 1e3:.3f} ms"))
        rows.append(_row("triggerbox clock prediction error max (python emulator)", err.max() * 1e3, "ms", "", ""))

    rows += _host_stop_rows(5 if quick else 20)

    with PtyEmulator() as pe, TriggerBox.open(pe.path, **FAST) as box:
        rtt = _rtt(box, n_rtt)
        rows.append(_row("triggerbox round trip (emulator behind a pty)", np.median(rtt) * 1e3, "ms", "",
                         f"p99 {np.percentile(rtt, 99) * 1e3:.3f} ms; pyserial on a real tty"))

    if not _have_simavr():
        rows.append(_row("triggerbox simavr figures", float("nan"), "", "", "skipped: avr-gcc/simavr not installed"))
        return rows
    from labrig.triggerbox.simavr import SimavrHarness, build
    elf, harness = build()
    rows += _frequency_rows(SimavrHarness, elf, harness)
    with SimavrHarness(elf, harness) as h, TriggerBox(open_serial(h.path), **FAST) as box:
        rtt = _rtt(box, n_rtt)
        rows.append(_row("triggerbox round trip (firmware in simavr, pty)", np.median(rtt) * 1e3, "ms", "",
                         f"p99 {np.percentile(rtt, 99) * 1e3:.3f} ms; emulator faster than real time"))
    with SimavrHarness(elf, harness, realtime=True) as h, TriggerBox(open_serial(h.path), **FAST) as box:
        def s1_time():
            s0 = h.rx_commands(b"S0")[-1]
            return [t for t in h.rx_commands(b"S1") if t > s0][0]
        err, jitter, clock = _clock_error(
            box, lambda s1: [hh for t, lv, hh in h.edges_host_time() if lv == 1 and t >= s1], s1_time, seconds)
        note = (f"max {err.max() * 1e3:.3f} ms over {len(err)} pulses; fit rms {clock.residual * 1e3:.3f} ms; "
                f"the throttled emulator's own jitter: median {np.median(jitter) * 1e3:.3f} ms")
        rows.append(_row("triggerbox clock prediction error median (simavr, real time)", np.median(err) * 1e3,
                         "ms", f"{np.median(jitter) * 1e3:.3f} ms (emulator jitter)", note))
        rows.append(_row("triggerbox clock prediction error max (simavr, real time)", err.max() * 1e3, "ms",
                         f"{jitter.max() * 1e3:.3f} ms (emulator jitter)", ""))
    return rows


if __name__ == "__main__":
    for r in run(quick=True):
        print(f"{r['benchmark']:<66} {r['value']:10.4f} {r['unit']:<4} {r['baseline']:<30} {r['note']}")
