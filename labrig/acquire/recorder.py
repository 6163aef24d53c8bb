"""The recorder: one synchronized trial of N pulses, every pulse and every frame accounted for.

Order of a trial (each step is where other recorders' users lost frames):
1. check cameras, triggerbox, RAM and free disk before touching anything;
2. set every camera to hardware trigger and arm it (counters restart), and only
   then start exactly N pulses (``box.pulses(n)``, which resets the box so
   pulse 0 is the first edge after arming);
3. one capture thread per camera copies each frame into a slot of its small
   pre-touched ring, maps it to its pulse with :class:`PulseMapper` (camera
   counter + hardware timestamp), so a lost frame is a missing row, never a
   shift, and hands it to the disk writer thread, which writes it into the
   trial file at once (O_DIRECT; labrig.acquire.diskwriter); the ring is in
   shared memory (labrig.acquire.spool), so a killed recorder's queued frames
   are written by the resume;
4. a saver debayers rows from the file into RGB during the trial (when the
   data rate is low enough) or right after it; an interrupted save leaves a
   resumable ``.partial`` (labrig.acquire.saving.resume_save);
5. the box's own pulse count, its clock model and raw clock samples, the
   cameras' skipped-frame counters and a :class:`TrialSummary` go in the file.
Faults (a camera stalls or disconnects, the box goes away, the disk fills,
cancel / Ctrl-C / SIGTERM / SIGHUP via *cancel*) end the trial: pulses stop,
every frame captured is kept, and the file is closed as incomplete with the
reason.

The API is blocking and thread-agnostic: the TUI calls ``record`` in a worker
thread with a ``cancel`` Event and a ``progress`` callback.
"""
from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np

from labrig.acquire import boxcheck, sensor_timing
from labrig.acquire.buffers import BufferPool, available_memory
from labrig.acquire.camera import Camera
from labrig.acquire.capture import Progress, TrialState, capture_camera
from labrig.acquire.diskwriter import DiskWriter
from labrig.acquire.spool import remove_sidecar, write_sidecar
from labrig.acquire.mapping import PulseMapper, cross_check
from labrig.acquire.saving import Saver, live_decider
from labrig.acquire.summary import CameraSummary, TrialSummary, achieved_rate
from labrig.store.diskio import measure_write_speed
from labrig.errors import (DeviceError, LabrigError,
                           RecordingError)
from labrig.protocols import TriggerSource
from labrig.store.caldir import load_caldir
from labrig.store.inbox import notify_saved
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, check_free_space, estimate_trial_bytes, trial_path

DRAIN_S = 2.0                 # after a cancel: s the cameras may take to deliver frames of pulses already sent
SPEED_CHECK_ABOVE = 100e6     # bytes/s of raw frames above which the disk's write speed is measured first
logger = logging.getLogger(__name__)


class Recorder:
    """Records trials from *cameras* (opened, configured) triggered by *box* (a TriggerBox)."""

    def __init__(self, config, box: TriggerSource, cameras: list[Camera], *, preview=None, save_mode: str = "auto",
                 stream_limit_mb_s: float = 150.0, stall_timeout_s: float | None = None,
                 writer_factory: Callable = TrialWriter.create, pool: BufferPool | None = None,
                 clock: Callable[[], float] = time.time):
        if save_mode not in ("auto", "stream", "after"):
            raise ValueError(f"save_mode must be 'auto', 'stream' or 'after', got {save_mode!r}")
        if not cameras:
            raise RecordingError("no cameras to record from")
        self.config, self.box, self.cameras = config, box, list(cameras)
        self.preview, self.save_mode, self.stream_limit_mb_s = preview, save_mode, stream_limit_mb_s
        self.stall_timeout_s, self.writer_factory, self.clock = stall_timeout_s, writer_factory, clock
        self.pool = pool if pool is not None else BufferPool()   # share one pool to keep buffers across trials
        self.speeds: dict[str, float] = {}     # measured disk write speed per directory (bytes/s)
        self.pre_warnings: list[str] = []
        self.backlog_frames = 0                # frames per camera expected to queue for the disk

    # ---------------------------------------------------------------- checks
    def specs(self) -> list[CameraSpec]:
        return [CameraSpec(c.name, c.width, c.height, c.bayer, c.side, c.serial) for c in self.cameras]

    def check(self, n_frames: int, rate_hz: float, path: Path, store_rgb: bool, store_raw: bool) -> None:
        """Raise RecordingError / DiskSpaceError unless a trial can start now."""
        if not isinstance(n_frames, int) or n_frames <= 0:
            raise RecordingError(f"number of frames must be a positive integer, got {n_frames!r}")
        if not rate_hz > 0:
            raise RecordingError(f"pulse rate must be positive, got {rate_hz!r}")
        for c in self.cameras:
            if c.state != "open":
                raise RecordingError(f"camera {c.name} is {c.state}; it must be open and not acquiring")
            if not c.capabilities.hardware_trigger:
                raise RecordingError(f"camera {c.name} cannot be hardware triggered")
            sensor_timing.check_camera(c, rate_hz)      # exposure + readout of the ROI's lines < period
        if not getattr(self.box, "connected", False):
            raise RecordingError("the triggerbox is not connected")
        try:
            self.box.query()
        except DeviceError as exc:
            raise RecordingError(f"the triggerbox does not answer: {exc}") from exc
        for p in (path, path.with_name(path.name + ".partial")):
            if p.exists():
                raise RecordingError(f"{p} already exists: choose another trial name")
        check_free_space(path.parent, estimate_trial_bytes(self.specs(), n_frames, store_rgb, store_raw,
                                                           capture_raw=True))
        self.backlog_frames = 0
        self.pre_warnings = self.disk_check(path.parent, n_frames, rate_hz)

    def disk_check(self, directory: Path, n_frames: int, rate_hz: float) -> list[str]:
        """Measure the disk (once per directory) when the raw rate is high; raise RecordingError when
        it cannot keep up and the backlog would not fit in RAM, warn when RAM absorbs it."""
        need = sum(c.width * c.height for c in self.cameras) * rate_hz
        if need < SPEED_CHECK_ABOVE:
            return []
        key = str(directory)
        if key not in self.speeds:
            self.speeds[key] = measure_write_speed(directory, nbytes=256 << 20)
        speed = self.speeds[key]
        if speed >= need * 1.1:
            return []
        total = need * n_frames / rate_hz
        backlog = total * (1 - speed / (need * 1.1))
        self.backlog_frames = min(n_frames, int(n_frames * backlog / total * 1.1) + 16)
        allowed = (available_memory() or 0) * self.pool.memory_share
        msg = (f"the disk at {directory} writes {speed / 1e6:.0f} MB/s but this trial produces "
               f"{need / 1e6:.0f} MB/s of raw frames")
        if backlog > allowed:
            raise RecordingError(f"{msg}; {backlog / 1e9:.1f} GB would queue in RAM ({allowed / 1e9:.1f} GB "
                                 "allowed): lower the rate, the ROI or the frames, or record to a faster disk")
        return [f"{msg}: about {backlog / 1e9:.1f} GB will queue in RAM until the disk catches up"]

    def rig_calibration(self):
        """The rig's current calibration (config ``calibration``), checked against the cameras, or None.

        Read at every trial, so a calibration saved between trials is attached
        to every trial taken after it.
        """
        caldir = getattr(self.config, "calibration", None)
        if caldir is None:
            return None
        try:
            cal = load_caldir(caldir)
        except LabrigError as exc:
            raise RecordingError(f"the rig calibration {caldir} cannot be used: {exc}") from exc
        names = [c.name for c in self.cameras]
        if cal.camera_names != names:
            raise RecordingError(f"the rig calibration {caldir} is for cameras {cal.camera_names}, "
                                 f"the rig has {names}: recalibrate or fix rig.toml")
        if any(cal.image_size != (c.width, c.height) for c in self.cameras):
            raise RecordingError(f"the rig calibration {caldir} was made at {cal.image_size[0]}x{cal.image_size[1]} "
                                 "px, which differs from the cameras' ROI: recalibrate")
        return cal

    # ---------------------------------------------------------------- trial
    def record(self, meta: TrialMeta, n_frames: int, *, rate_hz: float | None = None, path: str | Path | None = None,
               progress: Callable[[Progress], None] | None = None, cancel: threading.Event | None = None,
               store_rgb: bool = True, store_raw: bool | None = None) -> TrialSummary:
        cfg = self.config
        rate_hz = float(rate_hz if rate_hz is not None else cfg.triggerbox.rate_hz)
        store_raw = bool(cfg.store_raw if store_raw is None else store_raw)
        path = Path(path) if path is not None else trial_path(cfg.data_dir, meta)
        cancel = cancel or threading.Event()
        progress = progress or (lambda p: None)
        self.check(n_frames, rate_hz, path, store_rgb, store_raw)
        calibration = self.rig_calibration()
        buffers = self.pool.get([(n_frames, c.height, c.width) for c in self.cameras], rate_hz,
                                backlog_frames=self.backlog_frames)
        actual = float(self.box.set_rate(rate_hz))
        writer = self.writer_factory(path, cameras=self.specs(), n_frames=n_frames, rate_hz=actual, meta=meta,
                                     store_rgb=store_rgb, store_raw=store_raw, capture_raw=True,
                                     rig_config=_config_dict(cfg), calibration=calibration, check_disk=False)
        logger.info("recording %d frames at %.4f Hz from %d cameras into %s", n_frames, actual,
                    len(self.cameras), writer.path)
        partial = getattr(writer, "partial", None)
        if partial is not None:       # where a resume finds the frames still queued if this process is killed
            write_sidecar(partial, self.pool.token, self.pool.spools())
        state = TrialState()
        for w in self.pre_warnings:
            state.warn(w)
        mb_s = sum(c.width * c.height for c in self.cameras) * actual / 1e6
        mode = self.save_mode if self.save_mode != "auto" else (
            "stream" if mb_s <= self.stream_limit_mb_s else "after")
        disk = DiskWriter(writer, buffers, on_error=lambda e: state.fault(f"writing frames failed: {e}"))
        last_index = [-1] * len(buffers)
        finished = [threading.Event() for _ in buffers]
        saver = Saver(writer, [c.bayer for c in self.cameras], live_decider(buffers, last_index, finished, disk),
                      store_rgb=store_rgb, progress=lambda d, t: progress(Progress("save", d, t)),
                      on_error=None)   # RGB can be made later: a saver failure does not stop the capture
        saver.last_index, saver.finished = last_index, finished
        mappers = [PulseMapper(n_frames, actual, c.capabilities.first_counter) for c in self.cameras]
        stall = self.stall_timeout_s or max(0.5, 25.0 / actual)
        threads = [threading.Thread(target=capture_camera, name=f"capture-{c.name}",
                                    args=(i, c, buffers[i], mappers[i], state, saver, stall, disk, self.box,
                                          self.preview), daemon=True)
                   for i, c in enumerate(self.cameras)]
        save_thread = None
        t_capture = time.perf_counter()
        times: dict[str, float] = {}
        try:
            disk.start()
            try:
                # The box free-runs after boot: stop and zero it, and make sure (a round trip) that
                # it has stopped before arming, or cameras count stray pulses as the trial's first.
                self.box.reset()
                self.box.query()
                for c in self.cameras:
                    c.set_trigger("hardware")
                for c in self.cameras:
                    c.arm()
                for t in threads:
                    t.start()
                if mode == "stream":
                    save_thread = threading.Thread(target=saver.run, name="trial-saver", daemon=True)
                    save_thread.start()
                state.pulses_requested.set()
                self.box.pulses(n_frames)
                t_capture = time.perf_counter()
                state.pulses_started = time.monotonic()
                state.deadline = state.pulses_started + n_frames / actual + max(1.0, stall)
                self._wait(threads, buffers, mappers, n_frames, state, cancel, progress, saver)
            except KeyboardInterrupt:
                state.fault("interrupted (Ctrl-C)", drain=True)
                self._wait(threads, buffers, mappers, n_frames, state, cancel, progress, saver)
            except LabrigError as exc:
                state.fault(f"could not run the trial: {exc}")
                self._wait(threads, buffers, mappers, n_frames, state, cancel, progress, saver)
            finally:
                self._stop_devices(state)
                disk.finish()                      # every captured frame to disk before anything else
                if partial is not None and not any(sp.n_held() for sp in self.pool.spools() if sp is not None):
                    remove_sidecar(partial)        # nothing is queued any more: no spool to recover from
            capture_s = time.perf_counter() - t_capture
            try:
                writer.flush()
            except OSError as exc:
                state.fault(f"flushing the trial file failed: {exc}")
            last_pulse = (state.pulses_started or time.monotonic()) + (n_frames - 1) / actual
            if state.halted_at is not None:        # ended early: its last pulse came before the stop
                last_pulse = min(last_pulse, state.halted_at)
            times["raw_safe_s"] = time.monotonic() - last_pulse
            for ev in saver.finished:
                ev.set()
            # From here a cancel (a second Ctrl-C, SIGTERM...) stops the debayering only: the raw
            # frames are all on disk and the file is left resumable.
            cancel.clear()
            saver.cancel = cancel
            try:
                if save_thread is not None:
                    while save_thread.is_alive():
                        save_thread.join(0.1)
                else:
                    saver.run()
            except KeyboardInterrupt:
                saver.cancel.set()
                if save_thread is not None:
                    save_thread.join()
            times["rgb_ready_s"] = time.monotonic() - last_pulse
            return self._finish(writer, meta, n_frames, actual, buffers, mappers, state, saver, mode,
                                capture_s, store_rgb, store_raw, disk, times)
        except BaseException:
            disk.finish(timeout=5.0)
            if not writer.closed:
                writer.set_attrs(capture_complete=False, capture_reason=state.reason or "recorder failed")
                writer.close(complete=False, reason=state.reason or "recorder failed", final=False)
            raise

    def _wait(self, threads, buffers, mappers, n, state, cancel, progress, saver) -> None:
        last = None
        while any(t.is_alive() for t in threads if t.ident is not None):
            for t in threads:
                if t.ident is not None:
                    t.join(0.05)
            if cancel.is_set() and not state.stop.is_set():
                state.fault(getattr(cancel, "reason", "") or "cancelled by the user", drain=True)
            if state.stop.is_set() and state.halted_at is None:
                self._halt_box(state)      # the trial ended: no more pulses while the cameras drain
            if state.halted_at is not None and time.monotonic() > state.halted_at + DRAIN_S:
                state.quit.set()           # frames still not delivered by now are missing rows
            received = tuple(b.n_received for b in buffers)
            # a pulse is missing in a camera once a later pulse's frame has been mapped there
            missing = tuple(max(0, m.last_index + 1 - r) for m, r in zip(mappers, received))
            if (received, missing) != last:
                progress(Progress("capture", min(received), n, received=received, missing=missing))
                last = (received, missing)

    def _halt_box(self, state: TrialState) -> None:
        state.halted_at = time.monotonic()
        try:
            self.box.stop()
        except DeviceError as exc:
            logger.warning("stopping the triggerbox at the end of the trial failed: %s", exc)

    def _stop_devices(self, state: TrialState) -> None:
        try:
            self.box.stop()
        except DeviceError as exc:
            if not state.reason:
                state.fault(f"the triggerbox failed at the end of the trial: {exc}")
        for i, c in enumerate(self.cameras):
            try:
                c.stop()
            except DeviceError as exc:
                state.camera_errors.setdefault(i, f"stop failed: {exc}")

    def _finish(self, writer, meta, n_frames, rate, buffers, mappers, state, saver, mode, capture_s,
                store_rgb, store_raw, disk, times) -> TrialSummary:
        emitted, settings = boxcheck.report(self.box, self.config.triggerbox.port, n_frames)
        cams, warnings = [], list(state.warnings) + boxcheck.extra_pulse_warnings(settings)
        if settings.get("uncounted_pulse_possible") and state.after_last:
            warnings.append(f"the triggerbox was stopped as pulse {n_frames} rose (TCNT1 read 0): that pulse, which "
                            f"the box does not count, reached the cameras; pulses 0..{n_frames - 1} are kept in "
                            f"every camera, its frames are not stored")
        elif not settings.get("extra_pulses"):
            warnings += state.after_last
        for i, (c, b, m) in enumerate(zip(self.cameras, buffers, mappers)):
            try:
                counters = c.read_counters()
            except DeviceError as exc:
                counters = {"error": str(exc)}
            got = np.flatnonzero(b.written)        # what is on disk is what the trial has
            # a trial ended by a fault loses frames in flight: its counts are not compared with the box's
            timing, checks, mismatch = cross_check(c.name, m, b, counters,
                                                   None if state.reason else boxcheck.emitted_at_most(settings))
            warnings += checks
            cams.append(CameraSummary(c.name, n_frames, int(b.written.sum()), [int(k) for k in b.missing()],
                                      counters, [e.to_dict() for e in m.events] + [timing],
                                      achieved_rate(got, b.cam_ts[got]), state.camera_errors.get(i, "") or mismatch))
            lost = int(b.received.sum() - b.written.sum())
            if lost:
                warnings.append(f"{c.name}: {lost} captured frames could not be written: {disk.error}")
            if b.ring.grown:
                warnings.append(f"{c.name}: the disk fell behind; the frame ring grew by {b.ring.grown} frames")
            for key in ("transport_skipped", "api_skipped", "missed_triggers"):
                if isinstance(counters.get(key), int) and counters[key]:
                    warnings.append(f"{c.name}: camera reports {counters[key]} {key.replace('_', ' ')}")
        rates = [c.achieved_rate_hz for c in cams if np.isfinite(c.achieved_rate_hz)]
        ach = float(np.median(rates)) if rates else float("nan")
        ts = [(b.cam_ts[b.written], np.flatnonzero(b.written)) for b in buffers if b.written.any()]
        dur = float(np.median([(t[-1] - t[0]) + 1.0 / rate for t, _ in ts])) if ts else float("nan")
        reason = state.reason
        if emitted is not None and emitted < n_frames and not reason:
            reason = f"the triggerbox emitted only {emitted} of {n_frames} pulses"
        capture_reason = reason
        written = sum(int(b.written.sum()) for b in buffers)
        pending = (written - int(writer.rgb_written.sum())) if store_rgb else 0
        if saver.error is not None:
            warnings.append(f"saving RGB stopped at pulse {saver.next_row}: {saver.error}")
        if pending:
            why = f"saving failed: {saver.error}" if saver.error is not None else "saving interrupted"
            reason = (f"{reason}; " if reason else "") + (
                f"{why}: RGB for {pending} frames not made (raw frames kept; resume with "
                "`labrig record --resume-save`)")
        complete = not reason
        summary = TrialSummary(writer.path, complete, reason, n_frames, rate, emitted, cams, ach, dur, capture_s,
                               saver.seconds, mode, int(writer.bytes_written), saver.rgb_bytes,
                               sum(int(b.written.sum()) * b.frame_bytes for b in buffers), warnings,
                               raw_safe_s=times.get("raw_safe_s", float("nan")),
                               rgb_ready_s=times.get("rgb_ready_s", float("nan")), rgb_pending=pending)
        final = not pending
        try:
            writer.set_attrs(capture_complete=not capture_reason, capture_reason=capture_reason)
            writer.set_triggerbox(settings)
            clock = getattr(self.box, "clock", None)
            if clock is not None:
                writer.set_clock(clock.samples, dict(clock.fit))
            if not final:
                summary.path = writer.partial
            writer.set_summary(summary.to_dict())
        finally:
            t0 = time.perf_counter()
            try:
                summary.path = writer.close(complete=complete, reason=reason, final=final)   # fsync: part of saving
            except LabrigError as exc:
                summary.path = writer.partial
                summary.complete = False
                summary.reason = f"{summary.reason}; " if summary.reason else ""
                summary.reason += f"closing the file failed ({exc}); its frames are in {writer.partial}"
            summary.save_s += time.perf_counter() - t0
        if complete:
            logger.info("trial complete: %s", summary.path)
        else:
            logger.warning("trial incomplete (%s): %s", reason, summary.path)
        if summary.complete and final:
            notify_saved(summary.path, self.config.data_dir)   # the lab store's workers pick it up now
        return summary


def _config_dict(cfg) -> dict:
    try:
        return cfg.model_dump(mode="json")
    except AttributeError:
        return {}
