"""Ximea capture at the rig's full load: 4 cameras x 2048x700 RAW8 at 250 Hz, through the xiapi test double.

What is measured: frames lost in the driver queue (``api_skipped``) and the
process CPU time per captured frame, for labrig's capture (driver queue and
buffers sized before acquisition, each image written by the driver straight
into the preallocated trial row) against the baseline of the previous code in
the same run (the driver's default queue of 4 buffers, a fresh array per
frame from ``get_image_data_numpy`` and a second copy into the row).

The double (tests/acquire/fake_xiapi.py) stands in for XIMEA's C library: a
pulse thread plays the triggerbox (edges at 250 Hz to all 4 cameras), a
frame that finds the queue full is lost as in xiAPI, and the "driver" fills
each frame (one pass over 1.43 MB, the copy the real driver does). Capture
threads run as in the recorder (one per camera, counter-first rows).
"""
from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from labrig.acquire.backends.ximea import XimeaCamera  # noqa: E402
from labrig.acquire.camera import ROI, CameraSettings  # noqa: E402
from labrig.acquire.mapping import PulseMapper  # noqa: E402
from labrig.errors import DeviceTimeoutError  # noqa: E402
from tests.acquire.fake_xiapi import FakeDevice, make_xiapi  # noqa: E402

W, H, RATE, CAMS = 2048, 700, 250.0, 4


class BaselineXimeaCamera(XimeaCamera):
    """The capture path before this change: default driver queue, numpy copy out of the API's frame."""

    def _size_capture(self) -> None:
        self.capture_settings = {}

    def _get_frame(self, out, timeout_s):
        img = self._img
        img.bp, img.bp_size = None, 0
        try:
            self._cam.get_image(img, timeout=max(1, int(round(timeout_s * 1000))))
        except self._xi.Xi_error as exc:
            raise DeviceTimeoutError(str(exc)) from exc
        np.copyto(out, img.get_image_data_numpy())
        from labrig.acquire.camera import FrameMeta
        return FrameMeta(counter=int(img.acq_nframe), cam_timestamp=img.tsSec + img.tsUSec * 1e-6,
                         host_time=self.clock(), frame_number=int(img.nframe), width=int(img.width),
                         height=int(img.height))


class DefaultQueueXimeaCamera(XimeaCamera):
    """Frames straight into the row, but the driver's default queue (to separate the two effects)."""

    def _size_capture(self) -> None:
        self.capture_settings = {}


def _trial(cls, n: int, rows: np.ndarray) -> dict:
    devices = [FakeDevice(f"3170{i:04d}", sensor=(W, H)) for i in range(CAMS)]
    xi = make_xiapi(devices)
    cams = []
    for i, d in enumerate(devices):
        cam = cls(f"cam{i + 1}", serial=d.serial, xiapi=xi).open()
        cam.configure(CameraSettings(ROI(0, 0, W, H), exposure_us=1000.0))
        cam.set_trigger("hardware")
        cam.arm()
        cams.append(cam)
    received = [0] * CAMS
    done = threading.Event()

    def capture(ci):
        cam, mapper = cams[ci], PulseMapper(n, RATE)
        while True:
            k = mapper.expected_next()
            if k >= n:
                return
            try:
                _, meta = cam.get_frame(out=rows[ci, k], timeout_s=0.1)
            except DeviceTimeoutError:
                if done.is_set():
                    return
                continue
            got = mapper.add(meta.counter, meta.cam_timestamp)
            if got is not None:
                if got != k:
                    rows[ci, got] = rows[ci, k]
                received[ci] += 1

    threads = [threading.Thread(target=capture, args=(i,), daemon=True) for i in range(CAMS)]
    for t in threads:
        t.start()
    c0, w0 = time.process_time(), time.perf_counter()
    t0 = time.monotonic() + 0.05
    for k in range(n):
        t = t0 + k / RATE
        time.sleep(max(0.0, t - time.monotonic()))
        for d in devices:
            d.pulse(t)
    time.sleep(0.3)
    done.set()
    for t in threads:
        t.join(5.0)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    counters = []
    for c in cams:
        c.stop()
        counters.append(c.read_counters())
        c.close()
    got = sum(received)
    return {"received": got, "dropped": sum(x["api_skipped"] + x["transport_skipped"] for x in counters),
            "cpu_ms_per_frame": 1e3 * cpu / max(got, 1), "wall_s": wall,
            "queue": cams[0].capture_settings.get("buffers_queue_size", devices[0].params["buffers_queue_size"])}


def run(quick: bool) -> list[dict]:
    n = 100 if quick else 300
    rows = np.empty((CAMS, n, H, W), np.uint8)          # the trial buffers, pre-touched (as BufferPool does)
    rows.reshape(-1)[::4096] = 0
    base = _trial(BaselineXimeaCamera, n, rows)
    mid = _trial(DefaultQueueXimeaCamera, n, rows)
    new = _trial(XimeaCamera, n, rows)
    total = CAMS * n
    return [
        {"benchmark": "ximea capture: frames straight into the row, default queue (4)", "value": mid["dropped"],
         "unit": f"of {total} dropped", "baseline": "",
         "note": f"CPU {mid['cpu_ms_per_frame']:.3f} ms per frame: the queue, not the copy, loses frames"},
        {"benchmark": f"ximea capture {CAMS} x {W}x{H} at {RATE:g} Hz, {n} pulses: frames dropped",
         "value": new["dropped"], "unit": f"of {total}",
         "baseline": f"default queue (4), numpy copy: {base['dropped']} of {total}",
         "note": f"driver queue {new['queue']} frames; received {new['received']} (baseline {base['received']})"},
        {"benchmark": "ximea capture: process CPU time per captured frame", "value": round(new["cpu_ms_per_frame"], 3),
         "unit": "ms", "baseline": f"{base['cpu_ms_per_frame']:.3f} ms",
         "note": "incl. the double's driver fill of 1.43 MB per frame and the pulse thread"},
    ]


if __name__ == "__main__":
    for r in run(quick="--full" not in sys.argv):
        print(r)
