"""Import existing recordings (videos or image folders, one per camera) into a trial file.

Labs bring older recordings into labrig with ``labrig import``. Each camera
is one video file (anything OpenCV reads) or one folder of images (PNG/TIFF/
JPEG/BMP), sorted naturally (frame2 < frame10). Frames can be colour (stored
as RGB) or raw Bayer mosaics (``bayer=`` debayers them, raw kept too).
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Callable, Iterator

import cv2
import numpy as np

from labrig.conventions import DEFAULT_CAMERA_SIDES
from labrig.errors import ImportDataError, LabrigError
from labrig.store.trial import CameraSpec, TrialMeta, TrialWriter

IMAGE_SUFFIXES = {".png", ".tif", ".tiff", ".jpg", ".jpeg", ".bmp"}


def natural_key(name: str):
    """Sort key treating digit runs as numbers: frame2 < frame10, cam_2 < cam_10."""
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", name)]


def list_images(folder: Path) -> list[Path]:
    files = [p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()]
    if not files:
        raise ImportDataError(f"{folder}: no image files ({', '.join(sorted(IMAGE_SUFFIXES))})")
    return sorted(files, key=lambda p: natural_key(p.name))


class FrameSource:
    """Frames of one camera from a video or an image folder, as 8-bit arrays (RGB or mono)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise ImportDataError(f"{self.path}: no such file or folder")
        if self.path.is_dir():
            self.files = list_images(self.path)
            self.n_frames = len(self.files)
            first = self._read_image(self.files[0])
        else:
            self.files = None
            cap = cv2.VideoCapture(str(self.path))
            if not cap.isOpened():
                raise ImportDataError(f"{self.path}: OpenCV cannot open this as a video")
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
        self.height, self.width = first.shape[:2]
        self.mono = first.ndim == 2

    def _read_image(self, p: Path) -> np.ndarray:
        img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise ImportDataError(f"{p}: cannot read image (corrupt or unsupported)")
        if img.dtype != np.uint8:
            if img.dtype == np.uint16:
                img = (img >> 8).astype(np.uint8)
            else:
                raise ImportDataError(f"{p}: unsupported pixel type {img.dtype}")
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
                    yield cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
            finally:
                cap.release()


def import_recording(out: str | Path, sources: list[str | Path], *, camera_names: list[str] | None = None,
                     sides: list[str] | None = None, bayer: str | None = None, rate_hz: float = 250.0,
                     meta: TrialMeta | None = None, allow_gaps: bool = False, calibration=None,
                     progress: Callable[[int, int], None] | None = None) -> Path:
    """Build a trial file from one video or image folder per camera; returns the trial path."""
    from labrig.bayer import debayer
    if not sources:
        raise ImportDataError("give one video or image folder per camera")
    srcs = [FrameSource(s) for s in sources]
    names = camera_names or [f"cam{i + 1}" for i in range(len(srcs))]
    if len(names) != len(srcs):
        raise ImportDataError(f"{len(names)} camera names for {len(srcs)} sources")
    if sides is None:   # labrig's convention: cameras 1 and 2 see the right side, 3 and 4 the left
        sides = list(DEFAULT_CAMERA_SIDES[:len(srcs)]) if len(srcs) <= len(DEFAULT_CAMERA_SIDES) else \
            ["right" if i < (len(srcs) + 1) // 2 else "left" for i in range(len(srcs))]
    if len(sides) != len(srcs):
        raise ImportDataError(f"{len(sides)} camera sides for {len(srcs)} sources")
    counts = [s.n_frames for s in srcs]
    if len(set(counts)) > 1 and not allow_gaps:
        detail = ", ".join(f"{n}={c}" for n, c in zip(names, counts))
        raise ImportDataError(f"cameras have unequal frame counts ({detail}); "
                              "use --allow-gaps to import with the missing frames marked at the end")
    n_frames = max(counts)
    if bayer is not None:
        for n, s in zip(names, srcs):
            if not s.mono:
                raise ImportDataError(f"--bayer given but {n} ({s.path}) has colour frames, not raw mosaics")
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
                       "rate_hz": rate_hz})
    except BaseException as exc:
        kept = w.close(complete=False, reason=f"import failed: {exc}")
        if isinstance(exc, LabrigError):   # say where the frames imported so far went
            raise type(exc)(f"{exc}; the frames imported before it are kept in {kept} "
                            "(marked incomplete; delete it to import again)") from exc
        raise
    gaps = [n for n, c in zip(names, counts) if c < n_frames]
    return w.close(complete=not gaps, reason=f"frames missing at the end in {', '.join(gaps)}" if gaps else "")
