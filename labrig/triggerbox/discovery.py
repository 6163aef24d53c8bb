"""Find a triggerbox: pyserial's port listing by USB VID:PID, with pyusb as a diagnostic.

An Arduino Uno enumerates as 2341:0043 (/dev/ttyACM*); Nano clones use a CH340
(1a86:7523) or FTDI (0403:6001) bridge (/dev/ttyUSB*). When pyusb sees an
Arduino on the bus but no serial port exists, the message says why that
usually happens (cdc_acm driver, permissions) instead of "not found".
"""
from __future__ import annotations

from serial.tools import list_ports

from labrig.errors import DeviceNotFoundError

ARDUINO_IDS = {(0x2341, 0x0043), (0x2341, 0x0001), (0x2341, 0x0243), (0x2A03, 0x0043)}
BRIDGE_IDS = {(0x1A86, 0x7523), (0x0403, 0x6001), (0x10C4, 0xEA60)}


def candidate_ports() -> list[tuple[str, str]]:
    """[(device path, description)] of serial ports that may be a triggerbox, Arduinos first."""
    arduinos, bridges = [], []
    for info in list_ports.comports():
        ids = (info.vid, info.pid)
        if ids in ARDUINO_IDS:
            arduinos.append((info.device, f"Arduino {info.vid:04x}:{info.pid:04x} {info.serial_number or ''}".strip()))
        elif ids in BRIDGE_IDS:
            bridges.append((info.device, f"USB-serial bridge {info.vid:04x}:{info.pid:04x}"))
    return sorted(arduinos) + sorted(bridges)


def usb_arduinos() -> list[str]:
    """Arduino boards seen on the USB bus by pyusb (empty when pyusb has no backend)."""
    try:
        import usb.core
        found = usb.core.find(find_all=True, idVendor=0x2341) or []
        return [f"bus {d.bus} address {d.address} {d.idVendor:04x}:{d.idProduct:04x}" for d in found]
    except Exception:          # no libusb backend or no permission: this is only a diagnostic
        return []


def find_port() -> str:
    """The single most likely triggerbox port, or DeviceNotFoundError explaining what was seen."""
    ports = candidate_ports()
    if ports:
        return ports[0][0]
    seen = usb_arduinos()
    if seen:
        raise DeviceNotFoundError("an Arduino is on the USB bus (" + "; ".join(seen) + ") but has no serial "
                                  "port: load the cdc_acm driver or check the udev rule (firmware/triggerbox/README.md)")
    raise DeviceNotFoundError("no triggerbox found: no Arduino (2341:0043) or USB-serial bridge is plugged in; "
                              "give the port explicitly (--port /dev/ttyACM0) or use --port sim")
