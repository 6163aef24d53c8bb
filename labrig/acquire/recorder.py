"""The recorder: one synchronized trial of N pulses, every pulse and every frame accounted for.

Order of a trial (each step is where other recorders' users lost frames):
1. check cameras, triggerbox, RAM and free disk before touching anything;
2. set every camera to hardware trigger and arm it (counters restart), and only
   then start exactly N pulses (``box.pulses(n)``, which resets the box so
   pulse 0 is the first edge after arming);
3. one capture thread per camera copies frames into its preallocated,
   pre-touched buffer row given by :class:`PulseMapper` (camera counter +
   hardware timestamp), so a lost frame is a missing row, never a shift;
4. a saver debayers rows into the trial file during the trial (when the data
   rate is low enough) or right after it;
5. the box's own pulse count, its clock model and raw clock samples, the
   cameras' skipped-frame counters and a :class:`TrialSummary` go in the file.
Faults (a camera stalls or disconnects, the box goes away, the disk fills,
cancel / Ctrl-C) end the trial: pulses stop, frames so far are saved, and the
file is closed as incomplete with the reason.

The API is blocking and thread-agnostic: the TUI calls ``record`` in a worker
thread with a ``cancel`` Event and a ``progress`` callback.
"""
from __future__ import annotations

import dataclasses
import threading
import time
from pathlib import Path
from typing import Callable

import numpy as np

from labrig.acquire import boxcheck
from labrig.acquire.buffers import BufferPool
from labrig.acquire.camera import Camera
from labrig.acquire.mapping import MappingEvent, PulseMapper
from labrig.acquire.saving import Saver
from labrig.acquire.summary import CameraSummary, TrialSummary, achieved_rate
from labrig.errors import (DeviceDisconnectedError, DeviceError, DeviceTimeoutError, LabrigError,
                           RecordingError)
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter, check_free_space, estimate_trial_bytes, trial_path


@dataclasses.dataclass
class Progress:
    phase: str      # "capture" or "save"
    done: int
    total: int
    message: str = ""
    received: tuple[int, ...] = ()   # capture: frames received so far, per camera
    missing: tuple[int, ...] = ()    # capture: pulses passed without a frame so far, per camera


class _TrialState:
    """Shared by the capture threads and the main thread: the first fault ends the trial."""

    def __init__(self):
        self.stop = threading.Event()
        self.lock = threading.Lock()
        self.reason = ""
        self.camera_errors: dict[int, str] = {}
        self.warnings: list[str] = []
        self.pulses_started: float | None = None
        self.pulses_requested = threading.Event()
        self.deadline = float("inf")

    def warn(self, text: str) -> None:
        with self.lock:
            self.warnings.append(text)

    def fault(self, reason: str, cam: int | None = None) -> None:
        with self.lock:
            if cam is not None:
                self.camera_errors.setdefault(cam, reason)
            if not self.reason:
                self.reason = reason
        self.stop.set()


class Recorder:
    """Records trials from *cameras* (opened, configured) triggered by *box* (a TriggerBox)."""

    def __init__(self, config, box, cameras: list[Camera], *, preview=None, save_mode: str = "auto",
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
            if c.settings.exposure_us * 1e-6 >= 1.0 / rate_hz:
                raise RecordingError(f"camera {c.name}: exposure {c.settings.exposure_us:.0f} us is not shorter "
                                     f"than the pulse period {1e6 / rate_hz:.0f} us at {rate_hz} Hz")
        if not getattr(self.box, "connected", False):
            raise RecordingError("the triggerbox is not connected")
        try:
            self.box.query()
        except DeviceError as exc:
            raise RecordingError(f"the triggerbox does not answer: {exc}") from exc
        if not getattr(self.box, "extensions", 1):
            raise RecordingError("this triggerbox firmware (Straw Lab v14) cannot emit exactly N pulses, so "
                                 "frame counts could differ between cameras; flash firmware/triggerbox from labrig")
        for p in (path, path.with_name(path.name + ".partial")):
            if p.exists():
                raise RecordingError(f"{p} already exists: choose another trial name")
        check_free_space(path.parent, estimate_trial_bytes(self.specs(), n_frames, store_rgb, store_raw))

    def rig_calibration(self):
        """The rig's current calibration (config ``calibration``), checked against the cameras, or None.

        Read at every trial, so a calibration saved between trials is attached
        to every trial taken after it.
        """
        caldir = getattr(self.config, "calibration", None)
        if caldir is None:
            return None
        from labrig.calibrate.report import load_caldir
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
        buffers = self.pool.get([(n_frames, c.height, c.width) for c in self.cameras])
        actual = float(self.box.set_rate(rate_hz))
        writer = self.writer_factory(path, cameras=self.specs(), n_frames=n_frames, rate_hz=actual, meta=meta,
                                     store_rgb=store_rgb, store_raw=store_raw,
                                     rig_config=_config_dict(cfg), calibration=calibration, check_disk=False)
        state = _TrialState()
        mb_s = sum(c.width * c.height for c in self.cameras) * actual / 1e6
        mode = self.save_mode if self.save_mode != "auto" else (
            "stream" if mb_s <= self.stream_limit_mb_s else "after")
        saver = Saver(writer, buffers, [c.bayer for c in self.cameras], store_rgb=store_rgb, store_raw=store_raw,
                      progress=lambda d, t: progress(Progress("save", d, t)),
                      on_error=lambda e: state.fault(f"saving failed, trial stopped: {e}"))
        mappers = [PulseMapper(n_frames, actual, c.capabilities.first_counter,
                               use_timestamps=c.capabilities.hardware_timestamps) for c in self.cameras]
        stall = self.stall_timeout_s or max(0.5, 25.0 / actual)
        threads = [threading.Thread(target=self._capture, name=f"capture-{c.name}",
                                    args=(i, c, buffers[i], mappers[i], state, saver, stall), daemon=True)
                   for i, c in enumerate(self.cameras)]
        save_thread = None
        t_capture = time.perf_counter()
        try:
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
                state.fault("interrupted (Ctrl-C)")
                self._wait(threads, buffers, mappers, n_frames, state, cancel, progress, saver)
            except LabrigError as exc:
                state.fault(f"could not run the trial: {exc}")
                self._wait(threads, buffers, mappers, n_frames, state, cancel, progress, saver)
            finally:
                self._stop_devices(state)
            capture_s = time.perf_counter() - t_capture
            for ev in saver.finished:
                ev.set()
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
                state.fault("interrupted (Ctrl-C) while saving")
            return self._finish(writer, meta, n_frames, actual, buffers, mappers, state, saver, mode,
                                capture_s, store_rgb, store_raw)
        except BaseException:
            if not writer.closed:
                writer.close(complete=False, reason=state.reason or "recorder failed")
            raise

    def _capture(self, ci: int, cam: Camera, buf, mapper: PulseMapper, state: _TrialState, saver: Saver,
                 stall: float) -> None:
        n = buf.shape[0]
        last_frame = None
        try:
            while not state.stop.is_set():
                k_exp = mapper.expected_next()
                if k_exp >= n:
                    return
                slot = buf.raw[k_exp]
                try:
                    _, meta = cam.get_frame(out=slot, timeout_s=min(0.1, stall))
                except DeviceTimeoutError:
                    now = time.monotonic()
                    if state.pulses_started is None:
                        continue
                    if now > state.deadline:
                        return          # trial over: whatever did not come is missing
                    if now - (last_frame or state.pulses_started) > stall:
                        state.fault(boxcheck.diagnose_stall(self.box, cam.name, mapper.last_index, stall), ci)
                        return
                    continue
                except DeviceDisconnectedError as exc:
                    state.fault(f"camera {cam.name} disconnected after pulse {mapper.last_index}: {exc}", ci)
                    return
                except DeviceError as exc:
                    state.fault(f"camera {cam.name} failed after pulse {mapper.last_index}: {exc}", ci)
                    return
                last_frame = time.monotonic()
                if not state.pulses_requested.is_set():
                    # The box was reset and checked stopped before arming: this frame has no pulse.
                    mapper.events.append(MappingEvent("stray_frame", -1, f"frame (counter {meta.counter}) "
                                                      "before the trial's pulses were requested: discarded"))
                    mapper.first_counter = meta.counter + 1
                    continue
                k = mapper.add(meta.counter, meta.cam_timestamp)
                if k is None:
                    continue
                if k != k_exp:
                    buf.raw[k][...] = slot
                buf.store(k, meta.counter, meta.cam_timestamp, meta.host_time)
                saver.last_index[ci] = k
                if self.preview is not None:
                    self.preview.offer(ci, buf.raw[k], meta, k)
                if k == n - 1:
                    self._probe_extra(cam, mapper, state, buf.scratch)
                    return
        except Exception as exc:     # a bug must end the trial visibly, not hang it
            state.fault(f"capture thread of camera {cam.name} crashed: {exc!r}", ci)
        finally:
            saver.finished[ci].set()

    def _probe_extra(self, cam: Camera, mapper: PulseMapper, state: _TrialState, scratch) -> None:
        """After the last pulse, no frame may follow: one that does means a stray trigger shifted frames."""
        try:
            _, meta = cam.get_frame(out=scratch, timeout_s=3.0 / mapper.rate_hz)
        except DeviceError:
            return                       # timeout (the normal case) or the camera went away afterwards
        mapper.add(meta.counter, meta.cam_timestamp)     # records an extra_frame (or stray_frame) event
        state.warn(f"camera {cam.name} delivered a frame after the trial's last pulse (counter {meta.counter}): "
                   "a stray trigger may have shifted its frames; check its events")

    def _wait(self, threads, buffers, mappers, n, state, cancel, progress, saver) -> None:
        last = None
        while any(t.is_alive() for t in threads if t.ident is not None):
            for t in threads:
                if t.ident is not None:
                    t.join(0.05)
            if cancel.is_set():
                state.fault("cancelled by the user")
            received = tuple(b.n_received for b in buffers)
            # a pulse is missing in a camera once a later pulse's frame has been mapped there
            missing = tuple(max(0, m.last_index + 1 - r) for m, r in zip(mappers, received))
            if (received, missing) != last:
                progress(Progress("capture", min(received), n, received=received, missing=missing))
                last = (received, missing)

    def _stop_devices(self, state: _TrialState) -> None:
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
                store_rgb, store_raw) -> TrialSummary:
        emitted, settings = boxcheck.report(self.box, self.config.triggerbox.port, n_frames)
        cams, warnings = [], list(state.warnings)
        for i, (c, b, m) in enumerate(zip(self.cameras, buffers, mappers)):
            try:
                counters = c.read_counters()
            except DeviceError as exc:
                counters = {"error": str(exc)}
            got = np.flatnonzero(b.received)
            cams.append(CameraSummary(c.name, n_frames, int(b.received.sum()), [int(k) for k in b.missing()],
                                      counters, [e.to_dict() for e in m.events],
                                      achieved_rate(got, b.cam_ts[got]), state.camera_errors.get(i, "")))
            for key in ("transport_skipped", "api_skipped", "missed_triggers"):
                if isinstance(counters.get(key), int) and counters[key]:
                    warnings.append(f"{c.name}: camera reports {counters[key]} {key.replace('_', ' ')}")
        rates = [c.achieved_rate_hz for c in cams if np.isfinite(c.achieved_rate_hz)]
        ach = float(np.median(rates)) if rates else float("nan")
        ts = [(b.cam_ts[b.received], np.flatnonzero(b.received)) for b in buffers if b.received.any()]
        dur = float(np.median([(t[-1] - t[0]) + 1.0 / rate for t, _ in ts])) if ts else float("nan")
        reason = state.reason
        if saver.error is not None:
            reason = reason or f"saving failed: {saver.error}"
            warnings.append(f"saving stopped at pulse {saver.next_row}: {saver.error}")
        elif saver.next_row < n_frames:
            reason = reason or "saving was interrupted"
        complete = not reason
        if emitted is not None and emitted < n_frames and complete:
            complete, reason = False, f"the triggerbox emitted only {emitted} of {n_frames} pulses"
        summary = TrialSummary(writer.path, complete, reason, n_frames, rate, emitted, cams, ach, dur, capture_s,
                               saver.seconds, mode, int(writer.bytes_written), saver.rgb_bytes, saver.raw_bytes,
                               warnings)
        try:
            writer.set_triggerbox(settings)
            clock = getattr(self.box, "clock", None)
            if clock is not None:
                writer.set_clock(clock.samples, dict(clock.fit))
            writer.set_summary(summary.to_dict())
        finally:
            t0 = time.perf_counter()
            summary.path = writer.close(complete=complete, reason=reason)   # fsync: part of saving
            summary.save_s += time.perf_counter() - t0
        return summary


def _config_dict(cfg) -> dict:
    try:
        return cfg.model_dump(mode="json")
    except AttributeError:
        return {}
