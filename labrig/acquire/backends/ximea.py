"""Ximea USB3 cameras through the official ``xiapipy`` package (``from xiapipy import xiapi``).

Why it exists: the rig's cameras are Ximea; this is the only module that
talks to their SDK. ``xiapipy`` loads ``libm3api.so.2`` at import time, so it
is imported only when a Ximea camera is opened, and a missing package or
driver becomes a :class:`VendorSDKMissingError` saying what to install.

Rules from the vendor documentation (see ecosystem.md) applied here:
- RAW8 output; the CFA reported by the camera must match the configured pattern.
- ROI offsets stay even (Bayer phase) and sizes are multiples of the camera's
  increments; offsets are zeroed before the size changes, then set.
- The trigger (GPI port 1 in trigger mode, rising edge, frame start) is set
  before ``start_acquisition()``: the SDK refuses trigger changes while acquiring.
- ``recent_frame`` is never enabled (it silently skips frames); we disable it.
- ``acq_nframe`` (reset only by acquisition start) is the frame counter used
  for gap detection; ``tsSec``/``tsUSec`` is the camera timestamp.
- After each trial the transport/API skipped-frame and missed-trigger counters
  are read with ``set_counter_selector`` + ``get_counter_value``.
- Capture sized for hardware-triggered multi-camera capture (XIMEA's advice
  for high frame rates, set before ``start_acquisition``): the acquisition
  buffer (``acq_buffer_size``) is enlarged first, because the queue's maximum
  depends on it, then ``buffers_queue_size`` is raised to ``queue_frames``
  (clipped to its reported maximum: the driver's default of a few frames is
  ~16 ms of slack at 250 Hz) and ``acq_transport_buffer_commit`` to 32 buffers
  in flight; the buffer policy stays ``XI_BP_SAFE`` (never the unsafe one).
- Each image goes straight into the caller's preallocated row: ``Image.bp`` /
  ``bp_size`` point at it, so with ``XI_BP_SAFE`` the driver's one copy lands
  there (no per-frame array, no ``get_image_data_numpy`` copy).
``get_image``'s timeout is in milliseconds (xiGetImage), whatever its docstring says.
"""
from __future__ import annotations

import dataclasses
import importlib
import logging
import time
from typing import Callable

import numpy as np

from labrig.acquire.camera import Camera, CameraSettings, Capabilities, FrameMeta, TriggerMode
from labrig.errors import (ConfigError, DeviceDisconnectedError, DeviceError, DeviceNotFoundError,
                           DeviceTimeoutError, VendorSDKMissingError)


QUEUE_FRAMES = 128                 # driver queue: 0.5 s of slack at 250 Hz (184 MB for 2048x700 RAW8)
TRANSPORT_COMMIT = 32              # USB requests in flight
BUFFER_OVERHEAD = 4096             # bytes per queued buffer beyond the pixels (headers, alignment)

XI_TIMEOUT, XI_ACQUISITION_ALREADY_UP, XI_ACQUISITION_STOPED = 10, 41, 45
XI_NO_DEVICES_FOUND, XI_RESOURCE_OR_FUNCTION_LOCKED, XI_NOT_ENOUGH_BANDWIDTH = 56, 57, 111
_DISCONNECTED = {1, 46, 55, 56}   # invalid handle, stopped with error, device reset, no device

COUNTERS = {
    "transport_skipped": "XI_CNT_SEL_TRANSPORT_SKIPPED_FRAMES",
    "api_skipped": "XI_CNT_SEL_API_SKIPPED_FRAMES",
    "transport_transferred": "XI_CNT_SEL_TRANSPORT_TRANSFERRED_FRAMES",
    "missed_triggers": "XI_CNT_SEL_FRAME_MISSED_TRIGGER_DUETO_OVERLAP",
}
logger = logging.getLogger(__name__)
TRIGGER_SOURCES = {"hardware": "XI_TRG_EDGE_RISING", "software": "XI_TRG_SOFTWARE", "free_run": "XI_TRG_OFF"}


PACKAGE_HINT = "install the XIMEA Python API: `pip install 'labrig[ximea]'` (package xiapipy)"
DRIVER_HINT = ("the Python package is installed but XIMEA's driver library libm3api.so.2 is not loadable: install "
               "the XIMEA Software Package for Linux (https://www.ximea.com/support/wiki/apis/"
               "XIMEA_Linux_Software_Package), which puts it in /usr/lib; pip cannot install it")


def load_xiapi():
    """The vendor module ``xiapi`` (xiapipy, or the older ``ximea`` package) or VendorSDKMissingError.

    The message says what is really missing: the Python package (pip) or,
    with the package present, XIMEA's C driver library (the Software Package).
    """
    problems, driver_missing = [], False
    for pkg in ("xiapipy", "ximea"):
        try:
            return importlib.import_module(f"{pkg}.xiapi")
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.split(".")[0] == pkg:
                problems.append(f"{pkg}: not installed")
            else:
                problems.append(f"{pkg}: needs module {exc.name}")
        except (ImportError, OSError) as exc:     # OSError: libm3api.so.2 missing or unloadable
            driver_missing = True
            problems.append(f"{pkg}: {exc}")
    fix = DRIVER_HINT if driver_missing else PACKAGE_HINT + (", and the XIMEA Software Package for Linux for its "
                                                            "driver library libm3api.so.2")
    raise VendorSDKMissingError("cannot use Ximea cameras: " + "; ".join(problems) + ". To fix: " + fix)


def connected_serials(xi) -> list[str]:
    """Serial numbers of the Ximea cameras the driver sees (empty when none or not enumerable)."""
    out = []
    try:
        n = int(xi.Camera().get_number_devices())
    except (xi.Xi_error, RuntimeError):
        return out
    for i in range(n):
        try:
            sn = xi.Camera(dev_id=i).get_device_info_string("device_sn")
        except (xi.Xi_error, RuntimeError):
            continue
        out.append(sn.decode() if isinstance(sn, bytes) else str(sn))
    return out


class XimeaCamera(Camera):
    BACKEND = "ximea"
    CAPS = Capabilities(hardware_trigger=True, software_trigger=True, free_run=True, roi=True,
                        sensor_size=(2048, 700), first_counter=1, hardware_timestamps=True,
                        skipped_frame_counters=True, max_rate_hz=1000.0)

    def __init__(self, name: str, *, serial: str = "", index: int | None = None, bayer: str = "RGGB",
                 side: str = "right", gpi_port: int = 1, xiapi=None, clock: Callable[[], float] = time.time,
                 queue_frames: int = QUEUE_FRAMES):
        if not serial and index is None:
            index = 0
        super().__init__(name, bayer=bayer, side=side, serial=serial, clock=clock)
        self.index, self.gpi_port = index, gpi_port
        self._xi = xiapi
        self._cam = None
        self._img = None
        self.queue_frames = int(queue_frames)
        self.capture_settings: dict = {}      # what the driver accepted at the last arm()

    # ---- SDK calls with error translation
    def _call(self, what: str, fn, *args, **kw):
        try:
            return fn(*args, **kw)
        except self._xi.Xi_error as exc:
            raise self._error(what, exc) from exc

    def _error(self, what: str, exc: Exception) -> DeviceError:
        """The labrig error for an Xi_error, by its status code (see ecosystem.md)."""
        status = getattr(exc, "status", None)
        msg = f"camera {self.name} ({self._ident()}): {what} failed: {exc}"
        if status == XI_TIMEOUT:
            return DeviceTimeoutError(msg)
        if status == XI_NO_DEVICES_FOUND:
            return DeviceNotFoundError(msg + " (is the camera plugged into its own USB3 controller?)")
        if status == XI_RESOURCE_OR_FUNCTION_LOCKED:
            return DeviceError(msg + " (camera locked by another process, or left locked by a crash: "
                               "close other XIMEA programs or re-plug the camera)")
        if status == XI_NOT_ENOUGH_BANDWIDTH:
            return DeviceError(msg + " (not enough USB3 bandwidth: one camera per controller)")
        if status in _DISCONNECTED:
            return DeviceDisconnectedError(msg)
        return DeviceError(msg)

    def _ident(self) -> str:
        return f"SN {self.serial}" if self.serial else f"index {self.index}"

    # ---- hooks
    def _open(self) -> None:
        if self._xi is None:
            self._xi = load_xiapi()
        xi = self._xi
        if self.serial:
            cam = xi.Camera()
            try:
                cam.open_device_by_SN(str(self.serial))
            except xi.Xi_error as exc:
                err = self._error("open_device_by_SN", exc)
                if isinstance(err, DeviceNotFoundError):
                    found = connected_serials(xi)
                    err = DeviceNotFoundError(f"{err}; connected Ximea cameras: "
                                              f"{', '.join(found) if found else 'none'}")
                raise err from exc
        else:
            cam = xi.Camera(dev_id=int(self.index))
            self._call("open_device", cam.open_device)
            sn = self._call("get_device_info_string", cam.get_device_info_string, "device_sn")
            self.serial = sn.decode() if isinstance(sn, bytes) else str(sn)
        self._cam = cam
        self._img = xi.Image()
        try:
            name = cam.get_device_info_string("device_name")
            self.sensor_model = name.decode() if isinstance(name, bytes) else str(name)
        except xi.Xi_error:
            self.sensor_model = None           # unknown model: only exposure < period is checked
        try:
            self._setup(cam)
        except BaseException:
            self._cam = None
            try:
                cam.close_device()
            except xi.Xi_error:
                pass            # already failing: the first error is the one to report
            raise

    def _setup(self, cam) -> None:
        c = self._call
        c("set_imgdataformat", cam.set_imgdataformat, "XI_RAW8")
        c("disable_recent_frame", cam.disable_recent_frame)      # never return only the newest frame
        c("set_buffer_policy", cam.set_buffer_policy, "XI_BP_SAFE")
        cfa = c("get_cfa", cam.get_cfa)
        want = f"XI_CFA_BAYER_{self.bayer}"
        if cfa != want:
            raise ConfigError(f"camera {self.name} ({self._ident()}) reports colour filter {cfa}, "
                              f"but the config says bayer = {self.bayer!r}")
        c("set_offsetX", cam.set_offsetX, 0)
        c("set_offsetY", cam.set_offsetY, 0)
        sensor = (int(c("get_width_maximum", cam.get_width_maximum)),
                  int(c("get_height_maximum", cam.get_height_maximum)))
        inc = (int(c("get_width_increment", cam.get_width_increment)),
               int(c("get_height_increment", cam.get_height_increment)))
        off = (max(2, int(c("get_offsetX_increment", cam.get_offsetX_increment))),
               max(2, int(c("get_offsetY_increment", cam.get_offsetY_increment))))
        exp = (float(c("get_exposure_minimum", cam.get_exposure_minimum)),
               float(c("get_exposure_maximum", cam.get_exposure_maximum)))
        gain = (float(c("get_gain_minimum", cam.get_gain_minimum)),
                float(c("get_gain_maximum", cam.get_gain_maximum)))
        self.CAPS = dataclasses.replace(XimeaCamera.CAPS, sensor_size=sensor, size_increment=inc,
                                        offset_increment=off, exposure_range_us=exp, gain_range_db=gain)
        self.settings = dataclasses.replace(self.settings, roi=dataclasses.replace(
            self.settings.roi, width=sensor[0], height=sensor[1]))

    def _configure(self, settings: CameraSettings) -> None:
        cam, c, r = self._cam, self._call, settings.roi
        c("set_offsetX", cam.set_offsetX, 0)
        c("set_offsetY", cam.set_offsetY, 0)
        c("set_width", cam.set_width, int(r.width))
        c("set_height", cam.set_height, int(r.height))
        c("set_offsetX", cam.set_offsetX, int(r.offset_x))
        c("set_offsetY", cam.set_offsetY, int(r.offset_y))
        c("set_exposure", cam.set_exposure, int(round(settings.exposure_us)))
        c("set_gain", cam.set_gain, float(settings.gain_db))

    def _set_trigger(self, mode: TriggerMode) -> None:
        cam, c = self._cam, self._call
        if mode == "hardware":
            c("set_gpi_selector", cam.set_gpi_selector, f"XI_GPI_PORT{self.gpi_port}")
            c("set_gpi_mode", cam.set_gpi_mode, "XI_GPI_TRIGGER")
            c("set_trigger_selector", cam.set_trigger_selector, "XI_TRG_SEL_FRAME_START")
        c("set_trigger_source", cam.set_trigger_source, TRIGGER_SOURCES[mode])

    def _arm(self) -> None:
        if self._call("is_recent_frame", self._cam.is_recent_frame):
            raise DeviceError(f"camera {self.name}: recent_frame is enabled; refusing to record (it skips frames)")
        self._size_capture()
        self._call("start_acquisition", self._cam.start_acquisition)

    def _size_capture(self) -> None:
        """Driver buffer, queue and transport commit for hardware-triggered capture (before acquiring)."""
        cam, c = self._cam, self._call
        payload = self.width * self.height + BUFFER_OVERHEAD
        want = max(1, self.queue_frames)
        size_max = int(c("get_acq_buffer_size_maximum", cam.get_acq_buffer_size_maximum))
        size = min(size_max, max(int(c("get_acq_buffer_size", cam.get_acq_buffer_size)), payload * (want + 2)))
        c("set_acq_buffer_size", cam.set_acq_buffer_size, size)
        queue = min(want, int(c("get_buffers_queue_size_maximum", cam.get_buffers_queue_size_maximum)))
        c("set_buffers_queue_size", cam.set_buffers_queue_size, queue)
        commit = min(TRANSPORT_COMMIT, int(c("get_acq_transport_buffer_commit_maximum",
                                             cam.get_acq_transport_buffer_commit_maximum)))
        c("set_acq_transport_buffer_commit", cam.set_acq_transport_buffer_commit, commit)
        self.capture_settings = {"acq_buffer_size": size, "buffers_queue_size": queue,
                                 "acq_transport_buffer_commit": commit, "buffer_policy": "XI_BP_SAFE"}
        if queue < want:
            logger.warning("camera %s: driver queue %d frames (wanted %d): its maximum for this ROI", self.name,
                           queue, want)

    def _get_frame(self, out: np.ndarray, timeout_s: float) -> FrameMeta:
        img = self._img
        addr = out.ctypes.data
        img.bp, img.bp_size = addr, out.nbytes          # XI_BP_SAFE: the driver copies into our row
        try:
            self._cam.get_image(img, timeout=max(1, int(round(timeout_s * 1000))))
        except self._xi.Xi_error as exc:
            if getattr(exc, "status", None) == XI_TIMEOUT:
                raise DeviceTimeoutError(f"camera {self.name}: no frame within {timeout_s:.3f} s "
                                         "(no trigger on GPI?)") from exc
            if not self._still_there():
                raise DeviceDisconnectedError(f"camera {self.name} ({self._ident()}) disconnected: {exc}") from exc
            raise self._error("get_image", exc) from exc
        host = self.clock()
        if (img.width, img.height) != (self.width, self.height):
            raise DeviceError(f"camera {self.name}: got a {img.width}x{img.height} frame, expected "
                              f"{self.width}x{self.height}")
        if img.bp != addr:                               # the API used memory of its own after all
            np.copyto(out, img.get_image_data_numpy())
        return FrameMeta(counter=int(img.acq_nframe), cam_timestamp=img.tsSec + img.tsUSec * 1e-6,
                         host_time=host, frame_number=int(img.nframe), width=int(img.width),
                         height=int(img.height))

    def driver_info(self) -> dict:
        """Driver/API version and the USB bandwidth the driver reports (for ``labrig doctor``)."""
        out = {"model": self.sensor_model}
        for key, getter in (("api_version", "get_api_version"), ("drv_version", "get_drv_version"),
                            ("available_bandwidth_mbps", "get_available_bandwidth")):
            fn = getattr(self._cam, getter, None)
            try:
                v = fn() if fn is not None else None
            except self._xi.Xi_error:
                v = None
            out[key] = v.decode() if isinstance(v, bytes) else v
        return out

    def _still_there(self) -> bool:
        try:
            return bool(self._cam.is_isexist())
        except self._xi.Xi_error:
            return False

    def _trigger_software(self) -> None:
        self._call("set_trigger_software", self._cam.set_trigger_software, 1)

    def _stop(self) -> None:
        self._call("stop_acquisition", self._cam.stop_acquisition)

    def _read_counters(self) -> dict[str, int]:
        out = {}
        for key, selector in COUNTERS.items():
            self._call("set_counter_selector", self._cam.set_counter_selector, selector)
            out[key] = int(self._call("get_counter_value", self._cam.get_counter_value))
        return out

    def _close(self) -> None:
        if self._cam is not None:
            cam, self._cam = self._cam, None
            self._call("close_device", cam.close_device)
