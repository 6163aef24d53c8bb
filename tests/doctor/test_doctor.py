"""labrig doctor: runs on the simulated rig; on a broken config lists every problem, each with its fix."""
import shutil

from labrig import cli
from labrig.config import ROI, CameraConfig, default_config
from labrig.doctor import host
from labrig.doctor.report import failed, format_table, run_doctor
from tests.acquire import fake_xiapi
from tests.acquire.fake_xiapi import FakeDevice, make_xiapi


def by_name(checks):
    return {c.name: c for c in checks}


def test_simulated_rig_passes(tmp_path, capsys):
    cfg = default_config().model_copy(update={"data_dir": tmp_path / "data"})
    checks = run_doctor(cfg, write_mb=8, frames=10)
    assert failed(checks) == [], format_table(checks)
    names = by_name(checks)
    for n in ("triggerbox port", "firmware", "clock model", "camera cam1", "sensor timing cam4", "free disk",
              "write speed"):
        assert n in names
    assert "+5.0% margin" in names["sensor timing cam1"].detail      # 1 ms + 700 lines at 250 Hz
    assert not (tmp_path / "data").exists(), "the doctor must not leave files behind"
    rc = cli.main(["doctor", "--write-mb", "4", "--frames", "10"])
    out = capsys.readouterr().out
    assert "clock model" in out and "sensor timing cam1" in out and rc in (0, 1)


def broken_config(tmp_path, serials=("31700151", "31700152")):
    cams = [CameraConfig(name=f"cam{i + 1}", backend="ximea", serial=s, exposure_us=3000.0,
                         roi=ROI(width=2048, height=700)) for i, s in enumerate(serials)]
    cfg = default_config().model_copy(update={"data_dir": tmp_path / "data", "cameras": cams})
    cfg.triggerbox.port = "/dev/ttyLABRIG-NOSUCHPORT"
    return cfg


def small_disk(monkeypatch):
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=2 * 10 ** 9))


def test_broken_config_lists_every_problem_with_its_fix(tmp_path, monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, "xiapipy", None)
    monkeypatch.setitem(__import__("sys").modules, "ximea", None)
    small_disk(monkeypatch)
    checks = run_doctor(broken_config(tmp_path), write_mb=4)
    bad = by_name(failed(checks))
    assert set(bad) == {"triggerbox port", "Ximea driver", "free disk"}
    assert all(c.fix for c in bad.values())
    assert "/dev/ttyLABRIG-NOSUCHPORT does not exist" in bad["triggerbox port"].detail
    assert "xiapipy" in bad["Ximea driver"].fix
    names = by_name(checks)
    assert names["camera cam1"].status == "skip" and names["firmware"].status == "skip"
    t = names["sensor timing cam1"]                # no driver, no model: only exposure < period is known
    assert t.status == "warn" and "unknown" in t.detail and t.fix
    table = format_table(checks)
    assert table.count("fix:") >= len(bad) and "problem(s)" in table


def test_cameras_by_serial_usb_link_and_sensor_timing(tmp_path, monkeypatch):
    devices = [FakeDevice("31700151", bandwidth_mbps=300)]          # cam2's serial is not on the bus
    xi = make_xiapi(devices)
    fake_xiapi.install(monkeypatch, xi)
    checks = run_doctor(broken_config(tmp_path), write_mb=4)
    names = by_name(checks)
    assert names["camera cam1"].status == "ok" and "MQ022" in names["camera cam1"].detail
    assert names["camera cam2"].status == "fail"
    assert "serial 31700152 is not connected; connected Ximea cameras: 31700151" in names["camera cam2"].detail
    assert names["USB link cam1"].status == "fail" and "USB3" in names["USB link cam1"].fix
    t = names["sensor timing cam1"]
    assert t.status == "fail" and "readout 2800 us" in t.detail and "exposure below 1200 us" in t.fix
    assert names["Ximea driver"].status == "ok" and "4.28.00" in names["Ximea driver"].detail


def test_permissions_and_modemmanager(tmp_path, monkeypatch):
    port = tmp_path / "ttyACM9"
    port.write_text("")
    port.chmod(0)
    monkeypatch.setattr(host.os, "access", lambda p, mode: False)
    c = host.check_permissions(str(port))[0]
    assert c.status == "fail" and "dialout" in c.fix
    proc = tmp_path / "proc"
    (proc / "812").mkdir(parents=True)
    (proc / "812" / "comm").write_text("ModemManager\n")
    mm = host.check_modemmanager(str(port), proc)[0]
    assert mm.status == "warn" and "ID_MM_DEVICE_IGNORE" in mm.fix
    (proc / "812" / "comm").write_text("bash\n")
    assert host.check_modemmanager(str(port), proc)[0].status == "ok"
    assert host.check_permissions("sim")[0].status == "skip"


def test_frame_spool_is_checked(tmp_path):
    """The doctor says whether frames queued for the disk would survive a killed recorder (labrig.acquire.spool)."""
    cfg = default_config()
    ok = host.check_frame_spool(cfg, tmp_path)
    assert ok[0].status == "ok" and "survive a killed recorder" in ok[0].detail
    gone = host.check_frame_spool(cfg, None)
    assert gone[0].status == "warn" and "lost if the recorder is killed" in gone[0].detail and gone[0].fix
