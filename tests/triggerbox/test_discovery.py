"""Finding the box from pyserial's port listing (the listing is replaced by a fixed one)."""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from labrig.errors import DeviceNotFoundError
from labrig.triggerbox import discovery


def port(device, vid, pid, serial=None):
    return SimpleNamespace(device=device, vid=vid, pid=pid, serial_number=serial)


def test_prefers_an_arduino_uno_over_a_bridge(monkeypatch):
    ports = [port("/dev/ttyUSB0", 0x1A86, 0x7523), port("/dev/ttyS0", None, None),
             port("/dev/ttyACM1", 0x2341, 0x0043, "85735313")]
    monkeypatch.setattr(discovery.list_ports, "comports", lambda: ports)
    assert discovery.find_port() == "/dev/ttyACM1"
    assert [d for d, _ in discovery.candidate_ports()] == ["/dev/ttyACM1", "/dev/ttyUSB0"]


def test_nothing_plugged_in_says_what_to_do(monkeypatch):
    monkeypatch.setattr(discovery.list_ports, "comports", lambda: [port("/dev/ttyS0", None, None)])
    monkeypatch.setattr(discovery, "usb_arduinos", lambda: [])
    with pytest.raises(DeviceNotFoundError, match="--port"):
        discovery.find_port()


def test_arduino_on_usb_without_a_tty_points_at_the_driver(monkeypatch):
    monkeypatch.setattr(discovery.list_ports, "comports", lambda: [])
    monkeypatch.setattr(discovery, "usb_arduinos", lambda: ["bus 1 address 4 2341:0043"])
    with pytest.raises(DeviceNotFoundError, match="cdc_acm"):
        discovery.find_port()
