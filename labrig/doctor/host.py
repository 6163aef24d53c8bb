"""Host checks of the doctor: the triggerbox's serial port, permissions, ModemManager, disk space and speed,
and the shared memory that keeps frames queued for the disk through a killed recorder.

Why it exists: on a fresh Linux machine a triggerbox fails for reasons that
have nothing to do with labrig (the user is not in ``dialout``,
ModemManager probes /dev/ttyACM0 for a minute after plug-in, the port is not
there), and a trial fails late when the data directory is too small or too
slow. Each check says what it saw and the command that fixes it.
"""
from __future__ import annotations

import grp
import os
import shutil
import time
from pathlib import Path

from labrig.doctor.report import Check
from labrig.store.layout import CameraSpec, estimate_trial_bytes
from labrig.triggerbox import discovery


def _real_port(port: str) -> str | None:
    """The device path the config names (found for "auto"), or None for the simulated box."""
    if port == "sim":
        return None
    if port == "auto":
        ports = discovery.candidate_ports()
        return ports[0][0] if ports else ""
    return port


def check_port(port: str) -> list[Check]:
    if port == "sim":
        return [Check("triggerbox port", "ok", "simulated triggerbox (triggerbox.port = \"sim\")")]
    path = _real_port(port)
    if port == "auto" and not path:
        seen = discovery.usb_arduinos()
        detail = ("an Arduino is on the USB bus (" + "; ".join(seen) + ") but has no serial port") if seen else \
            "no Arduino (2341:0043) or USB-serial bridge found"
        return [Check("triggerbox port", "fail", f"triggerbox.port = \"auto\": {detail}",
                      "plug the triggerbox in (directly, not through a hub), or set triggerbox.port in rig.toml; "
                      "without cdc_acm loaded: `sudo modprobe cdc_acm`")]
    if not os.path.exists(path):
        others = ", ".join(p for p, _ in discovery.candidate_ports()) or "none"
        return [Check("triggerbox port", "fail", f"{path} does not exist (serial ports that may be a triggerbox: "
                      f"{others})", "plug the box in, or set triggerbox.port in rig.toml to one of the ports listed "
                      "(`ls /dev/ttyACM* /dev/ttyUSB*`)")]
    return [Check("triggerbox port", "ok", f"{path}" + (" (found by USB id)" if port == "auto" else ""))]


def _in_group(name: str) -> bool | None:
    try:
        gid = grp.getgrnam(name).gr_gid
    except KeyError:
        return None
    return gid in os.getgroups() or os.getegid() == gid or os.geteuid() == 0


def check_permissions(port: str) -> list[Check]:
    path = _real_port(port)
    if path is None:
        return [Check("permissions", "skip", "not needed for the simulated triggerbox")]
    if not path or not os.path.exists(path):
        return [Check("permissions", "skip", "no port to check (see triggerbox port)")]
    out = []
    if not os.access(path, os.R_OK | os.W_OK):
        out.append(Check("permissions", "fail", f"no read/write access to {path}",
                         "`sudo usermod -aG dialout $USER`, then log out and in again (or a udev rule with "
                         "MODE=\"0666\", see firmware/triggerbox/README.md)"))
    elif _in_group("dialout") is False:
        out.append(Check("permissions", "warn", f"{path} is accessible, but you are not in the dialout group "
                         "(a re-plugged box may come back without access)", "`sudo usermod -aG dialout $USER`"))
    else:
        out.append(Check("permissions", "ok", f"read/write access to {path}"))
    return out


def modemmanager_running(proc: Path = Path("/proc")) -> bool:
    for p in proc.glob("[0-9]*/comm"):
        try:
            if p.read_text().strip() == "ModemManager":
                return True
        except OSError:
            continue
    return False


def check_modemmanager(port: str, proc: Path = Path("/proc")) -> list[Check]:
    if _real_port(port) is None:
        return [Check("ModemManager", "skip", "not relevant for the simulated triggerbox")]
    if modemmanager_running(proc):
        return [Check("ModemManager", "warn", "ModemManager is running: it opens new /dev/ttyACM* ports to probe "
                      "for modems, which blocks or garbles the triggerbox for up to a minute after plug-in",
                      "`sudo systemctl disable --now ModemManager`, or a udev rule setting "
                      "ENV{ID_MM_DEVICE_IGNORE}=\"1\" for 2341:0043 (firmware/triggerbox/README.md)")]
    return [Check("ModemManager", "ok", "not running")]


def trial_rate(config) -> tuple[int, float]:
    """(raw bytes per pulse over all cameras, raw MB/s at the configured rate)."""
    per = sum(c.roi.width * c.roi.height for c in config.cameras)
    return per, per * config.triggerbox.rate_hz / 1e6


def _existing(path: Path) -> Path:
    p = Path(path).resolve()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_disk(config, data_dir, frames: int) -> list[Check]:
    specs = [CameraSpec(c.name, c.roi.width, c.roi.height) for c in config.cameras]
    need = estimate_trial_bytes(specs, frames, store_rgb=True, store_raw=bool(getattr(config, "store_raw", False)))
    where = _existing(Path(data_dir))
    free = shutil.disk_usage(where).free
    detail = (f"{free / 1e9:.1f} GB free at {where}; a {frames}-frame trial needs {need / 1e9:.1f} GB "
              f"({free // max(need, 1)} trials fit)")
    if free < need * 1.05:
        return [Check("free disk", "fail", detail, f"free space on {where}, or set data_dir in rig.toml to a larger "
                      "disk")]
    if free < need * 5:
        return [Check("free disk", "warn", detail, "fewer than 5 trials fit: free space before a session")]
    return [Check("free disk", "ok", detail)]


def check_write_speed(config, data_dir, write_mb: int) -> list[Check]:
    """Write *write_mb* MB to the data directory with fsync; compare with the trial's raw data rate."""
    where = _existing(Path(data_dir))        # (the data directory itself may not exist yet)
    probe = where / f".labrig-doctor-{os.getpid()}.tmp"
    block = os.urandom(1 << 20)
    try:
        t0 = time.perf_counter()
        with open(probe, "wb") as f:
            for _ in range(max(1, write_mb)):
                f.write(block)
            f.flush()
            os.fsync(f.fileno())
        mb_s = max(1, write_mb) / max(time.perf_counter() - t0, 1e-9)
    except OSError as exc:
        return [Check("write speed", "fail", f"cannot write to {where}: {exc}",
                      "check the disk (full? read-only?) or set data_dir in rig.toml")]
    finally:
        try:
            probe.unlink()
        except OSError:
            pass
    _, raw = trial_rate(config)
    rgb = 3 * raw
    detail = f"{mb_s:.0f} MB/s measured ({write_mb} MB, fsync) vs {raw:.0f} MB/s raw / {rgb:.0f} MB/s RGB per trial"
    if mb_s >= rgb:
        return [Check("write speed", "ok", detail + ": trials can be saved while recording")]
    return [Check("write speed", "warn", detail + f": frames are held in RAM and saved after each trial "
                  f"(~{rgb / mb_s:.1f} s of saving per s of recording)",
                  "for shorter waits between trials put data_dir on a faster disk (NVMe)")]


def check_frame_spool(config, directory: Path | None | str = "auto") -> list[Check]:
    """The frame rings' shared memory (labrig.acquire.spool): frames queued for the disk survive a kill only there."""
    from labrig.acquire.spool import spool_directory
    d = spool_directory() if directory == "auto" else (Path(directory) if directory else None)
    if d is None:
        return [Check("frame spool", "warn", "no writable /dev/shm: frames queued for the disk are lost if the "
                      "recorder is killed", "mount a tmpfs on /dev/shm (most Linux systems have one)")]
    per, _ = trial_rate(config)
    ring = per * max(8, int(0.25 * config.triggerbox.rate_hz))      # the ring's pre-touched slots
    free = shutil.disk_usage(d).free
    detail = f"{d}: {free / 1e9:.1f} GB free; the frame rings need {ring / 1e9:.2f} GB at the start of a trial"
    if free < ring:
        return [Check("frame spool", "warn", detail + ": slots beyond it are process memory (lost on a kill)",
                      f"enlarge {d} (mount -o remount,size=...)")]
    return [Check("frame spool", "ok", detail + " (queued frames survive a killed recorder)")]
