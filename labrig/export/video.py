"""Plain per-camera videos of a trial's stored frames, for DeepLabCut, SLEAP and DLTdv8.

One video per camera, ``<trial>_<camera>.<ext>``, every row of the trial as
one video frame (video frame k = trial row k = trigger pulse k; a missing
frame is written black so later frames keep their numbers), at the trial's
frame rate. The encoder was chosen by measurement
(``benchmarks/bench_export.py``; README "Exports"):

* ``h264`` (default): H.264 (libx264, CRF 17, preset ultrafast, yuv420p)
  in .mp4: visually lossless in luma, small (~1/260 of raw RGB), the fastest
  H.264 setting (~22 frames/s/core at 2048x700), and read by every
  neighbouring tool (OpenCV/ffmpeg in DLC and SLEAP, MATLAB's VideoReader
  in DLTdv8). Its 4:2:0 chroma halves colour resolution: PSNR ~36.4 dB
  against the debayered RGB, the error sitting at colour edges;
* ``h264-444``: H.264 4:4:4, CRF 12 (~39.7 dB, 1/250 of raw, ~7-8 frames/s/core),
  for colour-sensitive trackers; MATLAB on Windows may not decode 4:4:4;
* ``ffv1``: FFV1 in .mkv, lossless (bit-exact RGB), ~1/2.6 of raw, slow
  (~4.5 frames/s/core); read by ffmpeg/OpenCV (DLC, SLEAP), not by MATLAB;
* ``mjpeg``: Motion-JPEG .avi (quality 95), the old overlay's codec, for
  comparison only: larger and worse than H.264.

Frames go through PyAV (``pip install av``, the ``labrig[video]`` extra),
which carries its own ffmpeg. Odd widths/heights are padded by one
replicated pixel at the right/bottom for the 4:2:0 codecs (pixel
coordinates are unchanged).
"""
from __future__ import annotations

import importlib.util
import logging
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from labrig.errors import ConfigError, TrackingError

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Codec:
    name: str
    codec: str
    pix_fmt: str
    ext: str
    lossless: bool
    options: dict = field(default_factory=dict)
    even: bool = True          # needs even width and height (4:2:0 chroma)


CODECS = {
    "h264": Codec("h264", "libx264", "yuv420p", ".mp4", False, {"crf": "17", "preset": "ultrafast"}),
    "h264-444": Codec("h264-444", "libx264", "yuv444p", ".mp4", False, {"crf": "12", "preset": "veryfast"}),
    "ffv1": Codec("ffv1", "ffv1", "bgr0", ".mkv", True, {"level": "3", "slices": "4"}, even=False),
    "mjpeg": Codec("mjpeg", "mjpeg", "yuvj420p", ".avi", False, {"q:v": "2"}),
}
DEFAULT_CODEC = "h264"


def have_pyav() -> bool:
    return importlib.util.find_spec("av") is not None


def _need_av():
    if not have_pyav():
        raise ConfigError("plain video export needs PyAV: pip install av (or pip install 'labrig[video]')")
    import av
    return av


def video_name(trial_stem: str, camera: str, codec: str = DEFAULT_CODEC) -> str:
    """File name of one camera's video: ``<trial>_<camera><ext>`` (DLC/SLEAP/DLTdv8 use the stem)."""
    return f"{trial_stem}_{camera}{CODECS[codec].ext}"


def rate_fraction(rate_hz: float) -> Fraction:
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise TrackingError(f"a video needs a positive frame rate, got {rate_hz!r}")
    return Fraction(rate_hz).limit_denominator(1001)


def _pad_even(img: np.ndarray) -> np.ndarray:
    h, w = img.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return img
    return np.pad(img, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


def encode_frames(path: str | Path, frames: Iterable[np.ndarray], *, rate_hz: float, width: int, height: int,
                  codec: str = DEFAULT_CODEC, progress: Callable[[], None] | None = None) -> Path:
    """Encode (H, W, 3) u8 RGB frames into *path*; ``progress()`` is called once per frame."""
    av = _need_av()
    if codec not in CODECS:
        raise ConfigError(f"unknown video codec {codec!r}; expected one of {', '.join(CODECS)}")
    c = CODECS[codec]
    path = Path(path)
    w, h = (width + width % 2, height + height % 2) if c.even else (width, height)
    container = av.open(str(path), mode="w")
    try:
        stream = container.add_stream(c.codec, rate=rate_fraction(rate_hz))
        stream.width, stream.height, stream.pix_fmt = w, h, c.pix_fmt
        stream.options = dict(c.options)
        if c.codec == "mjpeg":
            stream.codec_context.qscale = 2
        for img in frames:
            if img.shape[:2] != (height, width):
                raise TrackingError(f"frame size {img.shape[1]}x{img.shape[0]} differs from {width}x{height}")
            img = _pad_even(img) if c.even else img
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
            if progress:
                progress()
        for packet in stream.encode():
            container.mux(packet)
    finally:
        container.close()
    return path


def read_video(path: str | Path) -> tuple[list[np.ndarray], float]:
    """Every frame of a video as RGB, and its frame rate, read the way DLC and SLEAP read videos (OpenCV)."""
    import cv2
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, img = cap.read()
        if not ok:
            break
        out.append(cv2.cvtColor(img, cv2.COLOR_BGR2RGB))
    fps = float(cap.get(cv2.CAP_PROP_FPS))
    cap.release()
    return out, fps


def camera_frames(reader, cam: int) -> Iterable[np.ndarray]:
    """Every row of one camera as (H, W, 3) u8 RGB; black where the frame is missing."""
    spec = reader.cameras[cam]
    missing = reader.missing(cam)
    black = np.zeros((spec.height, spec.width, 3), np.uint8)
    for k in range(reader.n_frames):
        yield black if missing[k] else reader.rgb(cam, k)


def write_videos(reader, out_dir: str | Path, *, trial_stem: str, codec: str = DEFAULT_CODEC,
                 progress: Callable[[int, int], None] | None = None) -> list[Path]:
    """One plain video per camera of the trial open in *reader*; returns the video paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    total = reader.n_frames * len(reader.cameras)
    done = [0]

    def tick() -> None:
        done[0] += 1
        if progress:
            progress(done[0], total)

    paths = []
    for ci, spec in enumerate(reader.cameras):
        p = out / video_name(trial_stem, spec.name, codec)
        n_missing = int(reader.missing(ci).sum())
        if n_missing:
            logger.warning("%s: %d missing frame(s) written black (video frame k = trial row k)", p.name, n_missing)
        encode_frames(p, camera_frames(reader, ci), rate_hz=reader.rate_hz, width=spec.width,
                      height=spec.height, codec=codec, progress=tick)
        paths.append(p)
    c = CODECS[codec]
    readme = out / "VIDEOS.txt"
    readme.write_text(
        "labrig plain videos\n===================\n"
        + "".join(f"{p.name}: camera {s.name}, {s.width}x{s.height}, {reader.n_frames} frames\n"
                  for p, s in zip(paths, reader.cameras))
        + f"codec {c.name} ({c.codec}, {c.pix_fmt}, {'lossless' if c.lossless else 'visually lossless'}), "
          f"{reader.rate_hz:g} frames/s (the trial's rate)\n"
          "video frame k = trial row k = trigger pulse k; missing frames are black\n"
          "DeepLabCut finds <video stem><scorer>.h5 beside each video (labrig export --format dlc);\n"
          "SLEAP: labels.slp links these videos (labrig export --format sleap);\n"
          "DLTdv8: load the videos in camera order with DLTcoefs_dltdv8.csv (labrig export --format dltdv).\n")
    return paths
