import numpy as np
import pytest

from labrig.bayer import mosaic
from labrig.acquire.preview import Preview


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def frame(v):
    return np.full((48, 64), v, np.uint8)


def test_decimates_to_max_rate_and_keeps_latest():
    clock = Clock()
    p = Preview(2, ["RGGB", None], max_hz=10.0, clock=clock)
    assert p.latest_raw(0) is None and p.latest_rgb(1) is None
    kept = []
    for k in range(25):                      # 250 Hz for 0.1 s
        clock.t = k / 250.0
        kept.append(p.offer(0, frame(k), pulse=k))
    assert kept.count(True) == 1 and p.offered[0] == 25
    clock.t = 0.1
    assert p.offer(0, frame(99), pulse=99)
    raw, pulse, _ = p.latest_raw(0)
    assert pulse == 99 and raw[0, 0] == 99
    raw[...] = 0                              # the reader gets a copy
    assert p.latest_raw(0)[0][0, 0] == 99


def test_never_blocks_the_recorder():
    p = Preview(1, ["RGGB"], max_hz=1000.0, clock=Clock())
    with p._locks[0]:                         # the UI is reading right now
        assert p.offer(0, frame(1)) is False  # skipped, not waited for
    assert p.offer(0, frame(2)) is True


def test_latest_rgb_is_small_colour_image():
    p = Preview(1, ["GBRG"], clock=Clock())
    rgb = np.zeros((48, 640, 3), np.uint8)
    rgb[..., 0] = 200
    p.offer(0, mosaic(rgb, "GBRG"), pulse=3)
    img, pulse = p.latest_rgb(0, max_width=100)
    assert pulse == 3 and img.shape[1] <= 100 and tuple(img[5, 5]) == (200, 0, 0)


def test_validation():
    with pytest.raises(ValueError, match="positive"):
        Preview(1, ["RGGB"], max_hz=0)
    with pytest.raises(ValueError, match="Bayer"):
        Preview(2, ["RGGB"])
