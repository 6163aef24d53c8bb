"""labrig.doctor: check what a rig needs before a session; one table with a fix for every failure.

``run_doctor(config) -> list[Check]`` (report), the checks themselves
(host: port, permissions, ModemManager, disk; devices: triggerbox firmware
and clock, cameras by serial, USB bandwidth, driver version, sensor timing),
and ``labrig doctor`` (commands). The TUI's Rig screen shows the same table.
"""
