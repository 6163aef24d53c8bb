import cv2
import numpy as np
import pytest

from labrig.bayer import OPENCV_CODES, debayer, half_size_rgb, mosaic, pattern_after_offset

PATCHES = {"red": (200, 0, 0), "green": (0, 180, 0), "blue": (0, 0, 220), "yellow": (210, 190, 0),
           "white": (230, 230, 230)}


def colour_target(cell: int = 16) -> np.ndarray:
    """Five flat colour patches side by side, each cell x cell pixels."""
    return np.concatenate([np.full((cell, cell, 3), rgb, np.uint8) for rgb in PATCHES.values()], axis=1)


@pytest.mark.parametrize("pattern", ["RGGB", "BGGR", "GRBG", "GBRG"])
def test_colour_target_round_trip(pattern):
    target = colour_target()
    rgb = debayer(mosaic(target, pattern), pattern)
    for i, (name, colour) in enumerate(PATCHES.items()):
        inner = rgb[4:12, i * 16 + 4:i * 16 + 12]     # away from patch edges: bilinear is exact on flat areas
        assert np.array_equal(inner.reshape(-1, 3).max(0), colour), (pattern, name)
        assert np.array_equal(inner.reshape(-1, 3).min(0), colour), (pattern, name)


def test_opencv_naming_trap_is_real():
    """The naive code for an RGGB sensor swaps red and blue: the mapping is not cosmetic."""
    target = colour_target()
    raw = mosaic(target, "RGGB")
    wrong = cv2.cvtColor(raw, cv2.COLOR_BayerRG2RGB)
    assert tuple(wrong[8, 8]) == (0, 0, 200)             # red patch comes out blue
    assert OPENCV_CODES["RGGB"] == cv2.COLOR_BayerBG2RGB
    assert tuple(debayer(raw, "RGGB")[8, 8]) == (200, 0, 0)


def test_out_buffer_and_edge_aware():
    raw = mosaic(colour_target(), "GRBG")
    out = np.zeros((16, 80, 3), np.uint8)
    assert debayer(raw, "GRBG", out=out) is out
    assert tuple(out[8, 8]) == (200, 0, 0)
    ea = debayer(raw, "GRBG", method="edge_aware")
    assert tuple(ea[8, 8]) == (200, 0, 0)


@pytest.mark.parametrize("bad, msg", [(np.zeros((5, 4), np.uint8), "even"), (np.zeros((4, 4), np.uint16), "uint8"),
                                      (np.zeros((4, 4, 3), np.uint8), "2-D")])
def test_rejects_bad_frames(bad, msg):
    with pytest.raises(ValueError, match=msg):
        debayer(bad, "RGGB")


def test_rejects_unknown_pattern_and_method():
    with pytest.raises(ValueError, match="Bayer pattern"):
        debayer(np.zeros((4, 4), np.uint8), "RGBG")
    with pytest.raises(ValueError, match="method"):
        debayer(np.zeros((4, 4), np.uint8), "RGGB", method="vng")
    with pytest.raises(ValueError, match="out must be"):
        debayer(np.zeros((4, 4), np.uint8), "RGGB", out=np.zeros((4, 4, 3), np.float32))


def test_pattern_after_offset():
    assert pattern_after_offset("RGGB", 0, 0) == "RGGB"
    assert pattern_after_offset("RGGB", 2, 4) == "RGGB"
    assert pattern_after_offset("RGGB", 1, 0) == "GRBG"
    assert pattern_after_offset("RGGB", 0, 1) == "GBRG"
    assert pattern_after_offset("RGGB", 1, 1) == "BGGR"
    # consistent with actually cropping a mosaic
    target = colour_target()
    raw = mosaic(target, "RGGB")
    assert np.array_equal(raw[1:-1, 1:-1], mosaic(target[1:-1, 1:-1], "BGGR"))


def test_half_size_rgb():
    small = half_size_rgb(mosaic(colour_target(), "BGGR"), "BGGR")
    assert small.shape == (8, 40, 3)
    assert tuple(small[4, 4]) == (200, 0, 0) and tuple(small[4, 8 + 4]) == (0, 180, 0)
