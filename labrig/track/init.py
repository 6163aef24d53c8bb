"""Initial paw positions and corrections: the CSV ``camera,paw,frame,x,y``.

camera is 1-based (1-4) or a camera name; paw is one of labrig.conventions.PAWS;
x, y are labrig pixels (0-based, upper-left origin). Rows at the first frame
(and optionally the one after) initialise the tracker; rows with a later frame
are corrections: when tracking reaches that frame the position is taken as
given and the filters are re-seeded there. A later row for the same
(camera, paw, frame) replaces an earlier one.
"""
from __future__ import annotations

import csv
from collections.abc import Sequence
import dataclasses
import io
import os

import numpy as np

from labrig.conventions import PAWS, paw_side
from labrig.errors import TrackingError

HEADER = ("camera", "paw", "frame", "x", "y")


@dataclasses.dataclass
class Points:
    """Given positions: {(frame, camera_index, paw_index): (x, y)}."""
    rows: dict = dataclasses.field(default_factory=dict)

    def frames(self) -> list[int]:
        return sorted({f for f, _, _ in self.rows})

    def at(self, frame: int) -> dict:
        """{(camera_index, paw_index): (x, y)} given at this frame."""
        return {(c, p): xy for (f, c, p), xy in self.rows.items() if f == frame}

    def split(self, first_frame: int, n_init_frames: int = 2) -> tuple["Points", "Points"]:
        """(init Points, correction Points): init are rows in [first, first + n_init)."""
        init = {k: v for k, v in self.rows.items() if first_frame <= k[0] < first_frame + n_init_frames}
        corr = {k: v for k, v in self.rows.items() if k[0] >= first_frame + n_init_frames}
        return Points(init), Points(corr)

    def merged(self, other: "Points") -> "Points":
        return Points({**self.rows, **other.rows})


def _camera_index(token: str, camera_names: Sequence[str], line: int) -> int:
    token = token.strip()
    if token in camera_names:
        return list(camera_names).index(token)
    try:
        i = int(token) - 1
    except ValueError:
        raise TrackingError(f"line {line}: unknown camera {token!r}; expected 1-{len(camera_names)} "
                            f"or one of {', '.join(camera_names)}") from None
    if not 0 <= i < len(camera_names):
        raise TrackingError(f"line {line}: camera {token} out of range 1-{len(camera_names)}")
    return i


def read_points(src: str | os.PathLike | io.TextIOBase, camera_names: Sequence[str], camera_sides: Sequence[str],
                size: tuple[int, int], n_frames: int | None = None) -> Points:
    """Parse an init/corrections CSV (path, text stream or CSV text) into :class:`Points`.

    Validates camera, paw (and that the paw is on the camera's side), frame and
    that (x, y) lies inside the image of size (W, H).
    """
    if isinstance(src, (str, os.PathLike)) and os.path.exists(src):
        try:
            with open(src, newline="", encoding="utf-8") as fh:
                text = fh.read()
        except (OSError, UnicodeDecodeError) as exc:
            raise TrackingError(f"cannot read init file {src}: not a text CSV ({exc})") from exc
    elif isinstance(src, str) and "," in src:
        text = src
    elif hasattr(src, "read"):
        text = src.read()
    else:
        raise TrackingError(f"init file not found: {src}")
    reader = csv.reader(io.StringIO(text))
    rows = [(i + 1, r) for i, r in enumerate(reader) if r and any(c.strip() for c in r)
            and not r[0].lstrip().startswith("#")]
    if not rows:
        raise TrackingError("init file is empty")
    if tuple(c.strip().lower() for c in rows[0][1]) == HEADER:
        rows = rows[1:]
    W, H = size
    out: dict = {}
    for line, r in rows:
        if len(r) != 5:
            raise TrackingError(f"line {line}: expected 5 columns camera,paw,frame,x,y, got {len(r)}")
        cam = _camera_index(r[0], camera_names, line)
        paw = r[1].strip()
        if paw not in PAWS:
            raise TrackingError(f"line {line}: unknown paw {paw!r}; expected one of {', '.join(PAWS)}")
        if paw_side(paw) != camera_sides[cam]:
            raise TrackingError(f"line {line}: camera {camera_names[cam]} sees the {camera_sides[cam]} "
                                f"side; it cannot track {paw}")
        try:
            frame = int(r[2]); x = float(r[3]); y = float(r[4])
        except ValueError:
            raise TrackingError(f"line {line}: frame, x, y must be numbers, got {r[2:]}") from None
        if frame < 0 or (n_frames is not None and frame >= n_frames):
            raise TrackingError(f"line {line}: frame {frame} outside the trial (0-{(n_frames or 1) - 1})")
        if not (np.isfinite(x) and np.isfinite(y) and 0 <= x <= W - 1 and 0 <= y <= H - 1):
            raise TrackingError(f"line {line}: position ({x}, {y}) of {paw} in {camera_names[cam]} "
                                f"is outside the {W}x{H} image")
        key = (frame, cam, PAWS.index(paw))
        if key in out and out[key] != (x, y):
            raise TrackingError(f"line {line}: {paw} in {camera_names[cam]} at frame {frame} is given twice "
                                f"with different positions {out[key]} and {(x, y)}")
        out[key] = (x, y)
    return Points(out)


def write_points(points: Points, path: str | os.PathLike, camera_names: Sequence[str]) -> None:
    """Write :class:`Points` as CSV (camera names, paw names)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(HEADER)
        for (f, c, p), (x, y) in sorted(points.rows.items()):
            w.writerow([camera_names[c], PAWS[p], f, f"{x:.2f}", f"{y:.2f}"])


def missing_at(init: Points, frame: int, camera_sides: Sequence[str]) -> list[str]:
    """The own-side paws of each camera that have no position at the frame ('front_right in camera 1')."""
    given = init.at(frame)
    return [f"{paw} in camera {c + 1}" for c, side in enumerate(camera_sides) for p, paw in enumerate(PAWS)
            if paw_side(paw) == side and (c, p) not in given]


def init_and_corrections(init: Points | None, corrections: Points, first_frame: int,
                         camera_sides: Sequence[str]) -> tuple[Points | None, Points]:
    """(the init clicks, the corrections after them) from an init file's rows and corrections.

    A click is a fact at every frame: corrections at the first frame replace the
    init's positions there; the frame after the first is part of the init (its
    velocity) only when every camera has both its paws there, else its rows are
    corrections of that frame.
    """
    rows = {**(init.rows if init is not None else {}), **corrections.rows}
    first = {k: v for k, v in rows.items() if k[0] == first_frame}
    second = {k: v for k, v in rows.items() if k[0] == first_frame + 1}
    later = {k: v for k, v in rows.items() if k[0] > first_frame + 1}
    if second and not missing_at(Points(second), first_frame + 1, camera_sides):
        first.update(second)
    else:
        later.update(second)
    return (Points(first) if first or init is not None else None), Points(later)


def check_complete(init: Points, first_frame: int, camera_sides: Sequence[str]) -> None:
    """Every camera needs a position for both paws of its side at the first frame."""
    missing = missing_at(init, first_frame, camera_sides)
    if missing:
        raise TrackingError(f"init file has no position at frame {first_frame} for: " + ", ".join(missing))
