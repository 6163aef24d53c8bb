"""Nothing lost at the rig: real `labrig record` subprocesses killed or signalled, full disks, races.

Each test is a case of issue 14's table; each failed on the code before it
(SIGKILL kept 0 frames; SIGTERM/SIGHUP had no handler; an interrupted save
printed 300/300 while the file had ~100; the loser of a creation race deleted
the winner's file; the free-space estimate ignored chunk padding).
"""
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from labrig.errors import DiskSpaceError, TrialFileError
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, estimate_trial_bytes, open_trial

ROOT = Path(__file__).resolve().parents[2]


def _config(tmp_path, n_cams=2, width=128, height=96, rate=250.0):
    cams = "\n".join(f'[[cameras]]\nname = "cam{i + 1}"\nroi = {{ offset_x = 0, offset_y = 0, width = {width}, '
                     f'height = {height} }}\n' for i in range(n_cams))
    p = tmp_path / "rig.toml"
    p.write_text(f'rig_name = "r"\ndata_dir = "data"\n[triggerbox]\nport = "sim"\nrate_hz = {rate}\n{cams}')
    return p


def _start(tmp_path, *args):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONFAULTHANDLER": "1"}
    return subprocess.Popen([sys.executable, "-m", "labrig.cli", "record", "-c", str(_config(tmp_path)),
                             "-s", "m", "-t", "t1", "--session", "s", "--prerender", "8", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path)


def _wait_for(proc, phase: str, done: int, timeout: float = 60.0) -> int:
    """Read the progress bar on stderr until *phase* reaches *done*; returns the count seen."""
    buf, t0 = b"", time.time()
    while time.time() - t0 < timeout:
        ch = proc.stderr.read1(4096)
        if not ch:
            break
        buf += ch
        for part in reversed(buf.replace(b"\n", b"\r").split(b"\r")):
            # labrig.progress: "capture: 60/600 (10%), eta 1 s" in a pipe, "capture [###...] 60/600" on a terminal
            m = re.match(rb"%s(?::| \[[#.]*\]) (\d+)/\d+" % re.escape(phase.encode()), part)
            if m:
                n = int(m.group(1))
                if n >= done:
                    return n
                break
    raise AssertionError(f"never saw {phase} >= {done} (exit code {proc.poll()}): {buf[-500:]!r}")


def _partial(tmp_path) -> Path:
    return tmp_path / "data" / "m" / "s" / "r-t1.h5.partial"


def test_sigkill_during_capture_keeps_every_written_frame_and_resumes(tmp_path):
    proc = _start(tmp_path, "-n", "600", "--save-mode", "after")
    seen = _wait_for(proc, "capture", 100)
    proc.kill()
    proc.wait(10)
    p = _partial(tmp_path)
    with open_trial(p) as r:
        assert not r.complete
        for c in range(2):
            rows = np.flatnonzero(~r.missing(c))
            # everything captured up to ~0.1 s before the kill: the frames in the disk writer's queue at the
            # instant of a SIGKILL are the only ones lost (10 frames flaked once at load ~8 on 2 cores)
            assert len(rows) >= seen - 25
            assert np.array_equal(rows, np.arange(len(rows)))
            assert np.array_equal(r.counters(c)[rows], rows + 1)
            assert all(r.raw(c, int(k)).any() for k in rows[::17])
            assert r.rgb(c, int(rows[-1])).shape == (96, 128, 3)   # readable before resuming
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONFAULTHANDLER": "1"}
    out = subprocess.run([sys.executable, "-m", "labrig.cli", "record", "--resume-save", str(p)],
                         capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 1 and "killed or crashed during capture" in out.stdout, out.stderr
    final = p.with_name("r-t1.h5")
    assert final.exists() and not p.exists()
    with open_trial(final) as r:
        assert not r.complete and "killed" in r.reason
        assert r.rgb_pending(0) == 0 and not r.has_raw(0)       # raw dropped once RGB is made
        kept = np.flatnonzero(~r.missing(0))
        # the frames on disk at the kill, plus those still queued, recovered from the shared-memory ring
        assert len(kept) >= max(len(rows), seen) and np.array_equal(kept, np.arange(len(kept)))
        assert np.array_equal(r.counters(0)[kept], kept + 1)
    assert not list(Path("/dev/shm").glob(f"labrig-spool-{proc.pid}-*"))   # the spool is gone


STUCK_DISK = """
import sys, time
from labrig.store.trial import TrialWriter
write_raw = TrialWriter.write_raw
def stuck(self, cam, frame, raw, **kw):     # a disk that stops answering after 20 frames
    if frame >= 20:
        time.sleep(3600)
    return write_raw(self, cam, frame, raw, **kw)
TrialWriter.write_raw = stuck
from labrig.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_sigkill_with_the_disk_stuck_keeps_every_captured_frame(tmp_path):
    """A frame captured is a frame kept: frames queued for a disk that stopped answering survive a SIGKILL
    (the ring is in shared memory, labrig.acquire.spool) and the resume writes every one of them."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONFAULTHANDLER": "1"}
    proc = subprocess.Popen([sys.executable, "-c", STUCK_DISK, "record", "-c", str(_config(tmp_path)),
                             "-s", "m", "-t", "t1", "--session", "s", "--prerender", "8", "-n", "600",
                             "--save-mode", "after"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path)
    seen = _wait_for(proc, "capture", 120)
    proc.kill()
    proc.wait(10)
    p = _partial(tmp_path)
    with open_trial(p) as r:
        on_disk = [int((~r.missing(c)).sum()) for c in range(2)]
    assert max(on_disk) <= 20                                  # the disk took 20 frames, no more
    out = subprocess.run([sys.executable, "-m", "labrig.cli", "record", "--resume-save", str(p)],
                         capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 1 and "recovered from the shared-memory frame ring" in out.stdout, out.stdout
    with open_trial(p.with_name("r-t1.h5")) as r:
        for c in range(2):
            kept = np.flatnonzero(~r.missing(c))
            assert len(kept) >= seen and np.array_equal(kept, np.arange(len(kept))), (c, len(kept), seen)
            assert np.array_equal(r.counters(c)[kept], kept + 1)
            assert r.rgb(c, int(kept[-1])).any()               # the recovered frames' pixels, debayered
    assert not list(Path("/dev/shm").glob(f"labrig-spool-{proc.pid}-*"))


@pytest.mark.parametrize("sig,why", [(signal.SIGTERM, "SIGTERM"), (signal.SIGHUP, "SIGHUP"),
                                     (signal.SIGINT, "SIGINT")])
def test_signals_end_the_trial_like_ctrl_c(tmp_path, sig, why):
    proc = _start(tmp_path, "-n", "600")
    _wait_for(proc, "capture", 50)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert b"Traceback" not in err and why.encode() in out
    final = tmp_path / "data" / "m" / "s" / "r-t1.h5"
    with open_trial(final) as r:
        assert not r.complete and why in r.reason
        got = [int((~r.missing(c)).sum()) for c in range(2)]
    for c, n in enumerate(got):        # the printed summary is what the file holds
        assert f"cam{c + 1}: {n}/600 frames".encode() in out
    assert 50 <= min(got) < 600


def test_interrupt_while_saving_leaves_a_resumable_file_and_a_true_summary(tmp_path):
    cfg = _config(tmp_path, n_cams=1, width=2048, height=700, rate=100.0)
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONFAULTHANDLER": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "labrig.cli", "record", "-c", str(cfg), "-s", "m", "-t", "t1",
                             "--session", "s", "--prerender", "4", "-n", "200", "--save-mode", "after"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=tmp_path)
    _wait_for(proc, "save", 5, timeout=120)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1 and b"Traceback" not in err
    p = _partial(tmp_path)
    with open_trial(p) as r:
        assert (~r.missing(0)).all()                       # every captured frame is in the file
        pending = r.rgb_pending(0)
    assert 0 < pending < 200 and b"cam1: 200/200 frames on disk" in out
    assert f"RGB not made for {pending} frames".encode() in out
    # the next start finishes it before recording
    out2 = subprocess.run([sys.executable, "-m", "labrig.cli", "record", "-c", str(cfg), "-s", "m", "-t", "t2",
                           "--session", "s", "--prerender", "4", "-n", "5"],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert "finishing the unfinished trial" in out2.stderr and out2.returncode == 0, out2.stderr
    with open_trial(p.with_name("r-t1.h5")) as r:
        assert r.complete and r.rgb_pending(0) == 0


CAMS = [CameraSpec("cam1", 2048, 700), CameraSpec("cam2", 2048, 700)]


def _meta(t="t1"):
    return TrialMeta("m", "s", t, "r")


def test_estimate_counts_chunk_padding_and_metadata(tmp_path):
    w = TrialWriter.create(tmp_path / "t.h5", cameras=CAMS, n_frames=20, rate_hz=250, meta=_meta(),
                           capture_raw=True)
    try:
        assert os.path.getsize(w.partial) <= estimate_trial_bytes(CAMS, 20, True, False, capture_raw=True)
    finally:
        w.close(False, "test", final=False)


@pytest.fixture
def small_disk(tmp_path):
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=150m", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode:
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.decode().strip()}); ENOSPC is injected in "
                    "test_recorder.py instead")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)])


def test_full_disk_is_found_before_arming(small_disk):
    """20 full frames x 2 cameras need ~230 MB with padding: refused up front, nothing left behind."""
    with pytest.raises(DiskSpaceError, match="not enough free disk space"):
        TrialWriter.create(small_disk / "t.h5", cameras=CAMS, n_frames=20, rate_hz=250, meta=_meta(),
                           capture_raw=True)
    assert not list(small_disk.iterdir())


def test_disk_filled_by_someone_else_during_the_trial(small_disk):
    """The file's space is reserved at creation: another process filling the disk cannot make the
    trial lose frames, and closing (metadata) still succeeds."""
    w = TrialWriter.create(small_disk / "t.h5", cameras=CAMS, n_frames=8, rate_hz=250, meta=_meta(),
                           capture_raw=True)
    filler = small_disk / "filler"
    with open(filler, "wb") as f:
        try:
            while True:
                f.write(b"\0" * (1 << 20))
                f.flush()
        except OSError:
            pass
    frame = np.full((700, 2048), 7, np.uint8)
    rgb = np.full((700, 2048, 3), 9, np.uint8)
    for c in range(2):
        for k in range(8):
            w.write_raw(c, k, frame, counter=k + 1, pulse=k)
            w.write_rgb(c, k, rgb)
    w.set_summary({"big": "x" * 100000})
    path = w.close()
    with open_trial(path) as r:
        assert r.complete and not r.has_raw(0) and (r.rgb(1, 7) == 9).all()


def test_two_writers_creating_one_trial_leave_exactly_the_winner(tmp_path):
    for rnd in range(20):
        path = tmp_path / f"t{rnd}.h5"
        barrier = threading.Barrier(2)
        out = []

        def make():
            barrier.wait()
            try:
                w = TrialWriter.create(path, cameras=CAMS[:1], n_frames=4, rate_hz=250, meta=_meta())
                w.write_rgb(0, 0, np.full((700, 2048, 3), 5, np.uint8))
                out.append(w)
            except TrialFileError as exc:
                out.append(exc)
        ts = [threading.Thread(target=make) for _ in range(2)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        writers = [o for o in out if isinstance(o, TrialWriter)]
        assert len(writers) == 1 and "already exists" in str([o for o in out if o not in writers][0])
        assert writers[0].partial.exists()          # the loser did not delete the winner's file
        writers[0].close()
        with open_trial(path) as r:
            assert (r.rgb(0, 0) == 5).all()


def test_spools_of_dead_recorders_are_swept_only_when_nothing_is_left_to_recover(tmp_path, monkeypatch):
    """/dev/shm is RAM: a dead recorder's spool is deleted when it holds no frame or its trial file is gone
    (deleted without a resume); while its .partial exists, its held frames stay for the resume."""
    from labrig.acquire import spool as sp
    monkeypatch.setattr(sp, "pid_alive", lambda pid: False)          # as if the recorder that made them had died
    partial = tmp_path / "r-t1.h5.partial"
    partial.write_bytes(b"")
    shm = tmp_path / "shm"
    shm.mkdir()
    held, empty = sp.Spool(shm, 8, 8, 4, label="cam1"), sp.Spool(shm, 8, 8, 4, label="cam2")
    i, slot = held.new_slot()
    slot[:] = 7
    held.hold(i, 99, pulse=3, counter=4, cam_ts=0.0, host_t=0.0)
    sp.write_sidecar(partial, 99, [held, empty])
    held._finalizer.detach()
    empty._finalizer.detach()                                      # the process "died": nothing unlinks them
    assert sp.sweep(shm) == 1                                      # the one holding nothing
    assert Path(held.records_path).exists()
    [got] = sp.held_frames(partial)[0]
    assert got.pulse == 3 and (got.pixels == 7).all()
    partial.unlink()                                               # the trial was deleted, never resumed
    assert sp.sweep(shm) == 1 and not list(shm.iterdir())
