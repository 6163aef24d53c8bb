import os
import signal
import subprocess
import sys
import textwrap

import h5py
import numpy as np
import pytest

from labrig.errors import ConfigError, DiskSpaceError, TrialFileError
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, check_free_space, open_trial, trial_path, validate

CAMS = [CameraSpec("cam1", 96, 64), CameraSpec("cam2", 96, 64, side="left")]


def _frame(i, c=0):
    rng = np.random.default_rng(1000 * c + i)
    return rng.integers(0, 256, (64, 96, 3), dtype=np.uint8)


def _meta(trial="t1"):
    return TrialMeta(subject="m1", session="s1", trial=trial, rig="rigA")


def test_roundtrip_with_gap_and_crops(tmp_path):
    p = trial_path(tmp_path, _meta())
    w = TrialWriter.create(p, cameras=CAMS, n_frames=10, rate_hz=250, meta=_meta(), store_raw=True)
    for i in range(10):
        for c in range(2):
            if (c, i) == (1, 4):
                w.mark_missing(c, i)
                continue
            w.write_frame(c, i, rgb=_frame(i, c), raw=_frame(i, c)[..., 1], counter=i, pulse=i,
                          cam_timestamp=i / 250, host_time=1e9 + i / 250)
    w.set_clock(np.arange(8.0).reshape(2, 4), {"gain": 0.004, "offset": 1.0})
    assert not p.exists()                                   # written under a temporary name
    assert w.close() == p and p.exists()
    with open_trial(p) as r:
        assert r.complete and r.n_frames == 10
        assert r.missing(1).tolist() == [i == 4 for i in range(10)]   # an explicit gap, not a shift
        assert np.array_equal(r.rgb("cam2", 5), _frame(5, 1))          # later frames stay at their pulse
        assert np.array_equal(r.crop(0, 3, 10, 50, 20, 90), _frame(3)[10:50, 20:90])
        assert np.array_equal(r.raw(0, 7), _frame(7)[..., 1])
        assert r.counters(1)[4] == -1 and r.counters(1)[5] == 5
        assert r.clock_fit["gain"] == 0.004
    assert validate(p) == []
    with h5py.File(p) as f:                                   # self-describing for h5dump / HDFView
        assert f.attrs["image_origin"] == "upper-left"
        assert f["cameras/cam1/rgb"].chunks is not None
        assert "units" in f["cameras/cam1/host_time"].attrs


def test_never_overwrites(tmp_path):
    p = tmp_path / "a.h5"
    TrialWriter.create(p, cameras=CAMS, n_frames=2, rate_hz=250, meta=_meta()).close(complete=False)
    with pytest.raises(TrialFileError, match="never overwrites"):
        TrialWriter.create(p, cameras=CAMS, n_frames=2, rate_hz=250, meta=_meta())
    before = p.read_bytes()
    w = TrialWriter.create(tmp_path / "b.h5", cameras=CAMS, n_frames=2, rate_hz=250, meta=_meta())
    w.path = p                                               # a file appearing under the final name
    with pytest.raises(TrialFileError, match="appeared meanwhile"):
        w.close()
    assert p.read_bytes() == before and (tmp_path / "b.h5.partial").exists()


@pytest.mark.parametrize("bad", ["../escape", "a/b", "..", "", ".hidden", "x" * 80, "a b"])
def test_user_names_cannot_escape_the_data_dir(tmp_path, bad):
    with pytest.raises(ConfigError):
        trial_path(tmp_path, TrialMeta(subject=bad, session="s", trial="t", rig="r"))
    with pytest.raises(ConfigError):
        trial_path(tmp_path, TrialMeta(subject="m", session=bad, trial="t", rig="r"))


def test_free_disk_checked_before_trial(tmp_path):
    with pytest.raises(DiskSpaceError, match="not enough free disk"):
        check_free_space(tmp_path, needed=10 ** 18)
    with pytest.raises(DiskSpaceError):
        TrialWriter.create(tmp_path / "huge.h5", cameras=[CameraSpec("c", 2048, 700)], n_frames=10 ** 9,
                           rate_hz=250, meta=_meta())
    assert not list(tmp_path.iterdir())


def test_corrupt_and_foreign_files_give_clear_errors(tmp_path):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all" * 100)
    with pytest.raises(TrialFileError, match="not a readable HDF5"):
        open_trial(junk)
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = 1
    with pytest.raises(TrialFileError, match="not a labrig trial"):
        open_trial(foreign)
    p = tmp_path / "t.h5"
    TrialWriter.create(p, cameras=CAMS, n_frames=3, rate_hz=250, meta=_meta()).close()
    data = p.read_bytes()
    (tmp_path / "trunc.h5").write_bytes(data[: len(data) // 3])
    with pytest.raises(TrialFileError):
        open_trial(tmp_path / "trunc.h5")
    with pytest.raises(TrialFileError, match="no such trial"):
        open_trial(tmp_path / "nothere.h5")


WRITER = textwrap.dedent("""
    import sys, time, numpy as np
    from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter
    w = TrialWriter.create(sys.argv[1], cameras=[CameraSpec("cam1", 96, 64)], n_frames=1000,
                           rate_hz=250, meta=TrialMeta("m", "s", "t", "r"), store_raw=True)
    for i in range(1000):
        img = np.full((64, 96, 3), i % 251, np.uint8)
        w.write_frame(0, i, rgb=img, raw=img[..., 0], counter=i, pulse=i)
        print(i, flush=True)
        if i >= 40:
            time.sleep(1)   # wait to be killed
""")


def test_sigkill_mid_trial_leaves_every_written_frame_readable(tmp_path):
    target = tmp_path / "killed.h5"
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(target)], stdout=subprocess.PIPE, text=True)
    last = -1
    for line in proc.stdout:
        last = int(line)
        if last >= 40:
            break
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = tmp_path / "killed.h5.partial"
    assert not target.exists() and partial.exists()
    with open_trial(partial) as r:
        assert not r.complete and "did not finish" in r.reason
        present = ~r.missing(0)
        assert present[: last + 1].all() and not present[last + 1:].any()
        for i in range(last + 1):
            assert r.rgb(0, i)[0, 0, 0] == i % 251 and r.raw(0, i)[5, 5] == i % 251
    assert any("incomplete" in p for p in validate(partial))


def test_incomplete_close_keeps_frames_and_reason(tmp_path):
    p = tmp_path / "t.h5"
    w = TrialWriter.create(p, cameras=CAMS, n_frames=5, rate_hz=250, meta=_meta())
    w.write_frame(0, 0, rgb=_frame(0), pulse=0)
    w.close(complete=False, reason="camera cam2 stopped delivering")
    with open_trial(p) as r:
        assert not r.complete and r.reason == "camera cam2 stopped delivering"
        assert np.array_equal(r.rgb(0, 0), _frame(0))


def test_bad_frames_rejected(tmp_path):
    w = TrialWriter.create(tmp_path / "t.h5", cameras=CAMS, n_frames=2, rate_hz=250, meta=_meta())
    with pytest.raises(TrialFileError, match="shape"):
        w.write_frame(0, 0, rgb=np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(TrialFileError, match="outside"):
        w.write_frame(0, 5, rgb=_frame(0))
    with pytest.raises(TrialFileError, match="without raw"):
        w.write_frame(0, 0, raw=_frame(0)[..., 0])
    w.close(complete=False, reason="test")


@pytest.mark.parametrize("rate", [0, -3.0, float("nan"), float("inf")])
def test_impossible_frame_rate_rejected(tmp_path, rate):
    with pytest.raises(TrialFileError, match="frame rate"):
        TrialWriter.create(tmp_path / "t.h5", cameras=CAMS, n_frames=2, rate_hz=rate, meta=_meta())
    assert list(tmp_path.iterdir()) == []


def test_trial_api_is_one_import_path_and_its_modules_import_in_any_order():
    """labrig.store.trial is split in three modules (layout, writer, reader); the documented
    names stay importable from labrig.store.trial, and no import order makes a cycle."""
    import labrig.store.trial as t
    for name in ("CameraSpec", "TrialMeta", "TrialWriter", "TrialReader", "open_trial", "validate",
                 "attach_calibration", "list_tracking_runs", "read_tracking_run", "write_tracking_run",
                 "safe_name", "trial_path", "check_free_space", "estimate_trial_bytes", "PARTIAL_SUFFIX"):
        assert hasattr(t, name), name
    for first in ("labrig.store.reader", "labrig.store.layout", "labrig.store.trial"):
        p = subprocess.run([sys.executable, "-c", f"import {first}; from labrig.store.trial import open_trial, TrialWriter"],
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr


def test_damaged_trial_gives_clear_errors_and_ls_goes_on(tmp_path):
    """A file that opens but lost a dataset or has a broken calibration: TrialFileError
    naming the problem from the reader and `labrig info`; `labrig ls` lists it as damaged
    (it was an h5py KeyError traceback that stopped the whole listing)."""
    from labrig.store.catalogue import catalogue, describe
    p = tmp_path / "t.h5"
    w = TrialWriter.create(p, cameras=CAMS, n_frames=2, rate_hz=250, meta=_meta())
    w.write_frame(0, 0, rgb=_frame(0))
    w.close(complete=False, reason="test")
    with h5py.File(p, "r+") as f:
        del f["cameras/cam1/missing"]
        f.create_group("calibration").attrs["calibration_json"] = "{not json"
    with open_trial(p) as r:
        with pytest.raises(TrialFileError, match="camera cam1 has no 'missing' dataset"):
            r.missing(0)
        with pytest.raises(TrialFileError, match="calibration is damaged"):
            r.calibration
        assert np.array_equal(r.rgb(0, 0), _frame(0))       # what is intact still reads
    with pytest.raises(TrialFileError, match="no 'missing' dataset"):
        describe(p)
    good = tmp_path / "g.h5"
    TrialWriter.create(good, cameras=CAMS, n_frames=2, rate_hz=250, meta=_meta("t2")).close()
    df = catalogue(tmp_path)
    assert len(df) == 2 and df.set_index("path").loc[str(p), "problems"].startswith("damaged: ")
    assert df.set_index("path").loc[str(good), "trial"] == "t2"


def _small_trial(tmp_path):
    p = trial_path(tmp_path, _meta())
    w = TrialWriter.create(p, cameras=CAMS, n_frames=2, rate_hz=250, meta=_meta())
    for i in range(2):
        for c in range(2):
            w.write_frame(c, i, rgb=_frame(i, c), counter=i, pulse=i, cam_timestamp=i / 250, host_time=i / 250)
    return w.close()


def test_a_write_waits_for_this_process_s_brief_readers_and_names_one_that_stays(tmp_path, monkeypatch):
    """The TUI lists and summarizes trials in threads while a key writes to one (k attaches a calibration):
    HDF5 refuses to open a file for writing that the process has open read-only. A brief reader is waited
    for; one that stays open gives an error that says so (before: "not a readable HDF5 file (corrupt?)")."""
    import threading

    from labrig.store import reader as store_reader
    from labrig.store.tracks import TrackingRun
    from labrig.store.trial import list_tracking_runs, write_tracking_run
    p = _small_trial(tmp_path)
    run = TrackingRun.empty(2, 2, camera_names=["cam1", "cam2"], method="slic3d")
    r = open_trial(p)
    threading.Timer(0.3, r.close).start()                   # a list being read in another thread
    assert write_tracking_run(p, run) == "run_001"
    monkeypatch.setattr(store_reader, "IN_PROCESS_WAIT_S", 0.2)
    with open_trial(p):                                     # a view that keeps the trial open
        with pytest.raises(TrialFileError, match="open for reading elsewhere in this labrig process"):
            write_tracking_run(p, run)
    assert list_tracking_runs(p) == ["run_001"]
