"""Device checks of the doctor: triggerbox firmware and clock, cameras by serial, USB, driver, sensor timing.

Why it exists: before a session the rig must be complete and able to run at
the configured rate and ROI; each problem is named with its fix, and a
camera or box that cannot be reached does not stop the other checks.
"""
from __future__ import annotations

import os
import time

from labrig.acquire import sensor_timing
from labrig.acquire.backends.ximea import XimeaCamera, connected_serials, load_xiapi
from labrig.acquire.camera import ROI, CameraSettings
from labrig.doctor.report import Check
from labrig.errors import LabrigError, VendorSDKMissingError
from labrig.triggerbox.client import TriggerBox

CLOCK_SAMPLES = 12
CLOCK_RESIDUAL_OK_S = 1e-3
SIM_MODEL = "MQ022CG-CM"          # the simulated cameras model the paper's xiQ MQ022


def _open_box(config) -> TriggerBox:
    port = config.triggerbox.port
    if port == "sim":
        return TriggerBox.open("sim", clock_interval=None)
    kw = {"handshake_timeout": config.triggerbox.connect_timeout_s, "clock_interval": None}
    return TriggerBox.open(None if port == "auto" else port, **kw)


def check_triggerbox(config, box=None) -> list[Check]:
    port = config.triggerbox.port
    if port not in ("sim", "auto") and not os.path.exists(port):
        return [Check("firmware", "skip", "triggerbox not reachable (see triggerbox port)"),
                Check("clock model", "skip", "triggerbox not reachable")]
    own = box is None
    try:
        if own:
            box = _open_box(config)
    except LabrigError as exc:
        return [Check("firmware", "fail", f"the triggerbox does not answer: {exc}",
                      "check the USB cable and that the box runs triggerbox firmware (protocol 14): flash it with "
                      "`make -C firmware/triggerbox flash PORT=...`; close other programs using the port"),
                Check("clock model", "skip", "triggerbox not reachable")]
    try:
        return [_firmware(box), _clock(box, config.triggerbox.rate_hz, own)]
    finally:
        if own:
            box.close()


def _firmware(box) -> Check:
    if box.version != 14:
        return Check("firmware", "fail", f"protocol {box.version}", "flash firmware/triggerbox (protocol 14)")
    if box.extensions:
        return Check("firmware", "ok", f"protocol 14, labrig firmware (extension {box.extensions}: exactly-N "
                     "pulses, defined first pulse)")
    return Check("firmware", "warn", "protocol 14, Straw Lab firmware v14 (no exactly-N): recording works - the "
                 "host stops the box after N pulses; an extra pulse is possible and recorded",
                 "reflashing is recommended, not required: `make -C firmware/triggerbox flash PORT=...` "
                 "(the Straw Lab host tools keep working with it)")


def _clock(box, rate_hz: float, own: bool) -> Check:
    if own:
        box.set_rate(rate_hz)
        box.synchronize()
        for _ in range(CLOCK_SAMPLES):
            time.sleep(0.03)
            box.sample_clock()
    fit = box.clock.fit or {}
    if not fit.get("valid"):
        return Check("clock model", "fail", f"no valid fit from {fit.get('n_used', 0)} samples "
                     f"({fit.get('n_rtt_dropped', 0)} dropped for a slow round trip)",
                     "plug the box into the computer directly (no hub); close programs loading the USB bus")
    res = fit["residual_rms"]
    detail = f"residual {res * 1e3:.3f} ms rms over {fit.get('n_used')} samples at {box.rate_hz:.2f} Hz"
    if res > CLOCK_RESIDUAL_OK_S:
        return Check("clock model", "warn", detail + " (host times of frames are uncertain by this much)",
                     "plug the box in directly (no hub); `setserial /dev/ttyACM0 low_latency`")
    return Check("clock model", "ok", detail)


def _timing(name: str, model: str | None, exposure_us: float, lines: int, rate_hz: float) -> Check:
    r = sensor_timing.report(name, model, exposure_us, lines, rate_hz)
    if r.readout_us is None:
        status = "ok" if r.ok else "fail"
        return Check(f"sensor timing {name}", "warn" if r.ok else status, r.describe(),
                     r.error() if not r.ok else "the sensor model is unknown to labrig: check missed_triggers "
                     "in the first trial's summary")
    if not r.ok:
        return Check(f"sensor timing {name}", "fail", r.describe(), r.error().split("; ", 1)[-1])
    if r.margin < 0.03:
        return Check(f"sensor timing {name}", "warn", r.describe(), "little margin: shorten the exposure a bit")
    return Check(f"sensor timing {name}", "ok", r.describe())


def check_cameras(config, xiapi=None) -> list[Check]:
    rate = config.triggerbox.rate_hz
    out: list[Check] = []
    xcams = [c for c in config.cameras if c.backend == "ximea"]
    for c in config.cameras:
        if c.backend == "sim":
            out.append(Check(f"camera {c.name}", "ok", f"simulated ({c.roi.width}x{c.roi.height})"))
            out.append(_timing(c.name, SIM_MODEL, c.exposure_us, c.roi.height, rate))
    if not xcams:
        return out
    try:
        xi = xiapi if xiapi is not None else load_xiapi()
    except VendorSDKMissingError as exc:
        msg = str(exc)
        fix = msg.split("To fix: ", 1)[-1]
        out.append(Check("Ximea driver", "fail", msg.split(". To fix", 1)[0], fix))
        for c in xcams:
            out.append(Check(f"camera {c.name}", "skip", f"serial {c.serial or '-'}: not checked (no driver)"))
            out.append(_timing(c.name, None, c.exposure_us, c.roi.height, rate))
        return out
    found = connected_serials(xi)
    versions = None
    for c in xcams:
        ident = f"serial {c.serial}" if c.serial else f"index {c.index or 0}"
        if c.serial and c.serial not in found:
            out.append(Check(f"camera {c.name}", "fail", f"{ident} is not connected; connected Ximea cameras: "
                             f"{', '.join(found) if found else 'none'}",
                             "plug it in (one camera per USB3 controller), or correct its serial in rig.toml"))
            out.append(_timing(c.name, None, c.exposure_us, c.roi.height, rate))
            continue
        cam = XimeaCamera(c.name, serial=c.serial, index=c.index, bayer=c.bayer, side=c.side, xiapi=xi)
        try:
            cam.open()
            r = c.roi
            cam.configure(CameraSettings(ROI(r.offset_x, r.offset_y, r.width, r.height), c.exposure_us, c.gain_db))
            info = cam.driver_info()
        except LabrigError as exc:
            out.append(Check(f"camera {c.name}", "fail", f"{ident}: {exc}",
                             "close other programs using the camera, re-plug it, and check its settings in rig.toml"))
            out.append(_timing(c.name, None, c.exposure_us, c.roi.height, rate))
            continue
        finally:
            cam.close()
        out.append(Check(f"camera {c.name}", "ok", f"{ident}, {info.get('model') or 'model ?'}"))
        out.append(_bandwidth(c, info, rate))
        out.append(_timing(c.name, info.get("model"), c.exposure_us, c.roi.height, rate))
        versions = versions or info
    if versions is not None:
        api, drv = versions.get("api_version"), versions.get("drv_version")
        out.append(Check("Ximea driver", "ok" if api or drv else "skip",
                         f"API {api or '?'}, driver {drv or '?'}" if api or drv else "version not reported"))
    return out


def _bandwidth(c, info: dict, rate_hz: float) -> Check:
    need = c.roi.width * c.roi.height * 8 * rate_hz / 1e6 * 1.1       # Mbit/s with 10% protocol overhead
    have = info.get("available_bandwidth_mbps")
    if not isinstance(have, (int, float)):
        return Check(f"USB link {c.name}", "skip", "the driver does not report the link bandwidth")
    detail = f"{have:.0f} Mbit/s available, {need:.0f} Mbit/s needed at {rate_hz:g} Hz"
    if have < need:
        return Check(f"USB link {c.name}", "fail", detail + (" (a USB2 link?)" if have < 500 else ""),
                     "a USB3 port and cable, one camera per USB3 controller, no hub")
    return Check(f"USB link {c.name}", "ok", detail)
