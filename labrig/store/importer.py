"""Import existing recordings (videos or image folders, one per camera) into a trial file.

Labs bring older recordings into labrig with ``labrig import``. Each camera
is one video file (anything OpenCV reads) or one folder of images (PNG/TIFF/
JPEG/BMP), sorted naturally (frame2 < frame10). Frames can be colour (stored
as RGB) or raw Bayer mosaics (``bayer=`` debayers them, raw kept too).
"""
from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from pathlib import Path

import logging

import cv2
import numpy as np

from labrig.bayer import debayer
from labrig.conventions import default_camera_sides
from labrig.errors import ImportDataError, LabrigError
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter

logger = logging.getLogger(__name__)
DEFAULT_RATE_HZ = 250.0
IMAGE_SUFFIXES = {".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp"}


def natural_key(name: str):
    """Sort key treating digit runs as numbers: frame2 < frame10, cam_2 < cam_10."""
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", name)]


def list_images(folder: Path) -> list[Path]:
    files = [p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()]
    if not files:
        raise ImportDataError(f"{folder}: no image files ({', '.join(sorted(IMAGE_SUFFIXES))})")
    return sorted(files, key=lambda p: natural_key(p.name))


def _is_grey(img: np.ndarray, tol: int = 0) -> bool:
    """True for a 2D frame or a 3-channel frame whose channels are equal (within *tol* DN)."""
    if img.ndim == 2:
        return True
    a = img.astype(np.int16)
    return int(np.abs(a[..., 0] - a[..., 1]).max()) <= tol and int(np.abs(a[..., 1] - a[..., 2]).max()) <= tol


GREY_TOL = 2
"""Largest channel difference (DN) still counted as grey: lossy codecs store grey with near-neutral chroma."""


class ImportSource:
    """Frames of one camera from a video or an image folder, as 8-bit arrays (RGB or mono).

    ``rate_hz`` is the video's own frame rate (None for image folders or a
    video that does not say). A grey video, which OpenCV decodes as three
    equal channels, is read as one channel (``mono``), so a raw Bayer mosaic
    stored as a grey video imports with ``--bayer``. 16-bit images are
    scaled to 8 bits by the bit depth their first image uses (e.g. 12-bit
    data >> 4), and ``scale_note`` says so.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.rate_hz: float | None = None
        self.shift = 0
        self.scale_note = ""
        if not self.path.exists():
            raise ImportDataError(f"{self.path}: no such file or folder")
        if self.path.is_dir():
            self.files = list_images(self.path)
            self.n_frames = len(self.files)
            first = self._read_image(self.files[0], probe=True)
        else:
            self.files = None
            cap = cv2.VideoCapture(str(self.path))
            if not cap.isOpened():
                raise ImportDataError(f"{self.path}: OpenCV cannot open this as a video")
            fps = cap.get(cv2.CAP_PROP_FPS)
            self.rate_hz = float(fps) if fps and np.isfinite(fps) and 0 < fps < 1e5 else None
            n = 0
            first = None
            while True:   # count by decoding: CAP_PROP_FRAME_COUNT is an estimate for many codecs
                ok = cap.grab()
                if not ok:
                    break
                if first is None:
                    ok, first = cap.retrieve()
                    first = cv2.cvtColor(first, cv2.COLOR_BGR2RGB)
                n += 1
            cap.release()
            if n == 0:
                raise ImportDataError(f"{self.path}: video has no readable frames")
            self.n_frames = n
            self.grey_video = _is_grey(first, GREY_TOL)
            if self.grey_video:
                first = first[..., 1]
        self.height, self.width = first.shape[:2]
        self.mono = first.ndim == 2

    def _read_image(self, p: Path, probe: bool = False) -> np.ndarray:
        img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise ImportDataError(f"{p}: cannot read image (corrupt or unsupported)")
        if img.dtype != np.uint8:
            if img.dtype != np.uint16:
                raise ImportDataError(f"{p}: unsupported pixel type {img.dtype} (labrig imports 8- and 16-bit images)")
            if probe:
                bits = max(8, int(np.ceil(np.log2(int(img.max()) + 1))))
                self.shift = bits - 8
                self.scale_note = (f"{self.path}: 16-bit images whose first uses {bits} bits: scaled to the "
                                   f"8 bits labrig stores (value >> {self.shift}; brighter pixels later clip)")
                logger.warning(self.scale_note)
            img = np.minimum(img >> self.shift, 255).astype(np.uint8)
        if img.ndim == 3:
            if img.shape[2] == 4:
                img = img[..., :3]
            img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
        return img

    def frames(self) -> Iterator[np.ndarray]:
        if self.files is not None:
            for p in self.files:
                img = self._read_image(p)
                if img.shape[:2] != (self.height, self.width):
                    raise ImportDataError(f"{p}: size {img.shape[1]}x{img.shape[0]} differs from the "
                                          f"first image's {self.width}x{self.height}")
                yield img
        else:
            cap = cv2.VideoCapture(str(self.path))
            try:
                while True:
                    ok, img = cap.read()
                    if not ok:
                        break
                    img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
                    yield img[..., 1].copy() if self.grey_video else img
            finally:
                cap.release()


def choose_rate(srcs: list[ImportSource], names: list[str], rate_hz: float | None) -> tuple[float, str]:
    """The trial's frame rate and a note: --rate if given (a disagreeing video is reported), else the videos'."""
    rates = {n: s.rate_hz for n, s in zip(names, srcs) if s.rate_hz}
    if rate_hz is not None:
        if not np.isfinite(rate_hz) or rate_hz <= 0:
            raise ImportDataError(f"--rate must be a positive number, got {rate_hz!r}")
        off = {n: r for n, r in rates.items() if abs(r - rate_hz) > 1e-3 * rate_hz}
        if off:
            note = (f"--rate {rate_hz:g} Hz disagrees with the video frame rate of "
                    + ", ".join(f"{n} ({r:g} fps)" for n, r in off.items()) + f"; using {rate_hz:g} Hz as given")
            logger.warning(note)
            return rate_hz, note
        return rate_hz, ""
    if not rates:
        note = f"no frame rate in the sources (image folders): assuming {DEFAULT_RATE_HZ:g} Hz; give --rate"
        logger.warning(note)
        return DEFAULT_RATE_HZ, note
    vals = list(rates.values())
    if max(vals) - min(vals) > 1e-3 * max(vals):
        raise ImportDataError("the videos have different frame rates ("
                              + ", ".join(f"{n} {r:g} fps" for n, r in rates.items())
                              + "); give the trial's rate with --rate")
    rate = vals[0]
    logger.info("frame rate %g Hz from the video(s)", rate)
    return rate, ""


def import_recording(out: str | Path, sources: list[str | Path], *, camera_names: list[str] | None = None,
                     sides: list[str] | None = None, bayer: str | None = None, rate_hz: float | None = None,
                     meta: TrialMeta | None = None, allow_gaps: bool = False, calibration=None,
                     progress: Callable[[int, int], None] | None = None) -> Path:
    """Build a trial file from one video or image folder per camera; returns the trial path.

    ``rate_hz=None`` takes the videos' own frame rate (an error when they
    disagree; 250 Hz with a warning for image folders); a given rate that
    disagrees with a video's is used and reported (log warning, summary).
    Cameras of different frame sizes are imported with a warning.
    """
    if not sources:
        raise ImportDataError("give one video or image folder per camera")
    srcs = [ImportSource(s) for s in sources]
    names = camera_names or [f"cam{i + 1}" for i in range(len(srcs))]
    if len(names) != len(srcs):
        raise ImportDataError(f"{len(names)} camera names for {len(srcs)} sources")
    if sides is None:   # labrig's convention: cameras 1 and 2 see the right side, 3 and 4 the left
        sides = default_camera_sides(len(srcs))
    if len(sides) != len(srcs):
        raise ImportDataError(f"{len(sides)} camera sides for {len(srcs)} sources")
    counts = [s.n_frames for s in srcs]
    if len(set(counts)) > 1 and not allow_gaps:
        detail = ", ".join(f"{n}={c}" for n, c in zip(names, counts))
        raise ImportDataError(f"cameras have unequal frame counts ({detail}); "
                              "use --allow-gaps to import with the missing frames marked at the end")
    n_frames = max(counts)
    rate_hz, rate_note = choose_rate(srcs, names, rate_hz)
    sizes = {(s.width, s.height) for s in srcs}
    size_note = ""
    if len(sizes) > 1:
        size_note = "cameras have different frame sizes: " + ", ".join(
            f"{n} {s.width}x{s.height}" for n, s in zip(names, srcs))
        logger.warning(size_note)
    if bayer is not None:
        for n, s in zip(names, srcs):
            if not s.mono:
                raise ImportDataError(f"--bayer given but {n} ({s.path}) has colour frames, not raw mosaics")
            if s.width % 2 or s.height % 2:
                raise ImportDataError(f"--bayer: {n} is {s.width}x{s.height}; a Bayer mosaic has even sizes")
    meta = meta or TrialMeta(subject="imported", session="imported", trial=Path(out).stem, rig="import")
    specs = [CameraSpec(name=n, width=s.width, height=s.height, bayer=bayer, side=sd)
             for n, s, sd in zip(names, srcs, sides)]
    w = TrialWriter.create(out, cameras=specs, n_frames=n_frames, rate_hz=rate_hz, meta=meta,
                           store_rgb=True, store_raw=bayer is not None, calibration=calibration,
                           rig_config={"imported_from": [str(s.path) for s in srcs]})
    done, total = 0, sum(counts)
    try:
        for ci, s in enumerate(srcs):
            k = -1
            for k, img in enumerate(s.frames()):
                if k >= n_frames:
                    break
                if bayer is not None:
                    w.write_frame(ci, k, rgb=debayer(img, bayer), raw=img, pulse=k, counter=k)
                else:
                    rgb = img if img.ndim == 3 else np.repeat(img[..., None], 3, axis=2)
                    w.write_frame(ci, k, rgb=rgb, pulse=k, counter=k)
                done += 1
                if progress:
                    progress(done, total)
            for j in range(k + 1, n_frames):
                w.mark_missing(ci, j)
        w.set_summary({"imported_from": [str(s.path) for s in srcs], "frames_per_camera": counts,
                       "rate_hz": rate_hz, "video_rates_hz": [s.rate_hz for s in srcs],
                       "notes": [n for n in [rate_note, size_note] + [s.scale_note for s in srcs] if n]})
    except BaseException as exc:
        kept = w.close(complete=False, reason=f"import failed: {exc}")
        if isinstance(exc, LabrigError):   # say where the frames imported so far went
            raise type(exc)(f"{exc}; the frames imported before it are kept in {kept} "
                            "(marked incomplete; delete it to import again)") from exc
        raise
    gaps = [n for n, c in zip(names, counts) if c < n_frames]
    return w.close(complete=not gaps, reason=f"frames missing at the end in {', '.join(gaps)}" if gaps else "")


FrameSource = ImportSource   # the old name, kept for one release (not the tracker's or the simulator's source)
