"""CLI sub-commands of labrig.triggerbox (registered by labrig.cli).

``labrig triggerbox info|rate HZ|start|stop|pulses N [--port sim|/dev/...]``.
Each command opens the box, acts, prints one short report and closes it.
With ``--port sim`` the box is the Python emulator (state lives only for the
command); with no ``--port`` the box is found by USB VID:PID.
"""
from __future__ import annotations

import time

from labrig.errors import ConfigError


def _open(args):
    from labrig.triggerbox.client import TriggerBox
    kw = {"clock_interval": None}
    if args.boot_wait is not None:
        kw["boot_wait"] = args.boot_wait
    return TriggerBox.open(args.port, **kw)


def _info(args) -> int:
    with _open(args) as box:
        firmware = "labrig" if box.extensions else "Straw Lab (protocol 14, no labrig additions)"
        rtts = []
        for _ in range(max(1, args.samples)):
            send, count, tcnt, recv = box.query()
            rtts.append(recv - send)
        try:
            name = box.get_name()
        except Exception as exc:      # the name is informational; report why it is missing
            name = f"<unreadable: {exc}>"
        print(f"port: {args.port or '(found)'}")
        print(f"protocol: {box.version}  firmware: {firmware}")
        print(f"name: {name}")
        print(f"timer: prescaler /{box.prescaler}, ICR1 {box.icr1} -> {box.rate_hz:.6f} Hz")
        print(f"pulse count: {count} (TCNT1 {tcnt}); first pulse is count phase {box.first_pulse_count:g}")
        rtts.sort()
        print(f"round trip: median {rtts[len(rtts) // 2] * 1e3:.3f} ms, max {rtts[-1] * 1e3:.3f} ms "
              f"over {len(rtts)} queries")
    return 0


def _rate(args) -> int:
    try:
        hz = float(args.hz)
    except ValueError as exc:
        raise ConfigError(f"rate must be a number of Hz, got {args.hz!r}") from exc
    with _open(args) as box:
        try:
            actual = box.set_rate(hz)
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc
        if args.start:
            box.synchronize()
        print(f"rate: asked {hz:g} Hz, set {actual:.6f} Hz (prescaler /{box.prescaler}, ICR1 {box.icr1}, "
              f"error {(actual - hz) / hz * 1e6:+.2f} ppm){'; started' if args.start else ''}")
    return 0


def _start(args) -> int:
    with _open(args) as box:
        box.synchronize() if args.reset else box.start()
        print(f"started at {box.rate_hz:.6f} Hz" + (" (count reset: next pulse is pulse 0)" if args.reset else ""))
    return 0


def _stop(args) -> int:
    with _open(args) as box:
        box.reset() if args.reset else box.stop()
        _, count, _, _ = box.query()
        print(f"stopped; pulse count {count}")
    return 0


def _pulses(args) -> int:
    if args.n <= 0:
        raise ConfigError(f"pulse count must be positive, got {args.n}")
    with _open(args) as box:
        if args.rate is not None:
            try:
                box.set_rate(args.rate)
            except ValueError as exc:
                raise ConfigError(str(exc)) from exc
        t0 = time.monotonic()
        box.pulses(args.n, wait=True)
        _, count, _, _ = box.query()
        print(f"emitted {args.n} pulses at {box.rate_hz:.6f} Hz in {time.monotonic() - t0:.3f} s "
              f"(firmware count {count}); stopped")
    return 0


def register(subparsers) -> None:
    """Add this area's sub-commands to the labrig parser."""
    tb = subparsers.add_parser("triggerbox", help="drive the camera triggerbox (Arduino, protocol 14)")
    tbsub = tb.add_subparsers(dest="tb_command", metavar="ACTION")

    def common(p):
        p.add_argument("--port", default=None,
                       help="'sim' (emulator), a serial port such as /dev/ttyACM0, or omit to find the box")
        p.add_argument("--boot-wait", type=float, default=None,
                       help="seconds to wait after opening (the Uno resets on open; default 2, 0 for sim)")

    p = tbsub.add_parser("info", help="version, firmware kind, name, timer, count, round trip")
    common(p)
    p.add_argument("--samples", type=int, default=10, help="queries used for the round-trip figure")
    p.set_defaults(func=_info)

    p = tbsub.add_parser("rate", help="set the pulse rate (reports the rate actually produced)")
    common(p)
    p.add_argument("hz", help="pulse rate in Hz, e.g. 250")
    p.add_argument("--start", action="store_true", help="also reset the count and start")
    p.set_defaults(func=_rate)

    p = tbsub.add_parser("start", help="start the pulses (S1)")
    common(p)
    p.add_argument("--reset", action="store_true", help="reset the count first (S0, S1)")
    p.set_defaults(func=_start)

    p = tbsub.add_parser("stop", help="stop the pulses (S2; --reset: S0)")
    common(p)
    p.add_argument("--reset", action="store_true", help="also zero the count (S0)")
    p.set_defaults(func=_stop)

    p = tbsub.add_parser("pulses", help="emit exactly N pulses, then stop (labrig firmware)")
    common(p)
    p.add_argument("n", type=int, help="number of pulses")
    p.add_argument("--rate", type=float, default=None, help="set this rate first (Hz)")
    p.set_defaults(func=_pulses)

    tb.set_defaults(func=lambda args: (tb.print_help(), 1)[1])
