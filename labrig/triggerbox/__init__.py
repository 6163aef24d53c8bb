"""labrig.triggerbox: the camera triggerbox (Arduino Uno, Straw Lab protocol 14 + labrig additions).

protocol (pure encode/decode, rate maths) | link (framing, transactions) |
client (TriggerBox, which has a port) | clock (ClockModel) | emulator (the
firmware as a state machine) | ports (emulator in process or behind a pty,
fault injection, real serial) | discovery (USB VID:PID) | simavr (the real
firmware in simavr, for tests and benchmarks) | commands (CLI).
"""
