import pytest

from labrig.errors import TrackingError
from labrig.track.init import check_complete, read_points

NAMES = ["cam1", "cam2", "cam3", "cam4"]
SIDES = ["right", "right", "left", "left"]
SIZE = (640, 240)


def _read(text, n_frames=100):
    return read_points(text, NAMES, SIDES, SIZE, n_frames)


def test_reads_numbers_names_and_corrections(tmp_path):
    text = ("camera,paw,frame,x,y\n1,front_right,0,10,20\ncam2,hind_right,0,30.5,40\n"
            "# a comment\n3,front_left,7,5,6\n3,front_left,7,5,6\n")
    p = tmp_path / "init.csv"; p.write_text(text)
    pts = _read(str(p))
    assert pts.rows[(0, 0, 0)] == (10, 20) and pts.rows[(0, 1, 1)] == (30.5, 40)
    assert pts.rows[(7, 2, 2)] == (5, 6)                    # a repeated identical row is one point
    init, corr = pts.split(0)
    assert set(init.frames()) == {0} and corr.frames() == [7]


def test_two_different_rows_for_one_paw_are_refused(tmp_path):
    p = tmp_path / "init.csv"
    p.write_text("camera,paw,frame,x,y\n3,front_left,7,1,2\n3,front_left,7,5,6\n")
    with pytest.raises(TrackingError, match="given twice with different positions"):
        _read(str(p))


@pytest.mark.parametrize("row,msg", [
    ("5,front_right,0,1,1", "out of range"),
    ("camX,front_right,0,1,1", "unknown camera"),
    ("1,front_paw,0,1,1", "unknown paw"),
    ("1,front_left,0,1,1", "cannot track front_left"),
    ("1,front_right,0,700,10", "outside the 640x240 image"),
    ("1,front_right,0,-1,10", "outside"),
    ("1,front_right,200,1,1", "outside the trial"),
    ("1,front_right,0,1", "expected 5 columns"),
    ("1,front_right,a,1,1", "must be numbers"),
])
def test_bad_rows_raise_clear_errors(row, msg):
    with pytest.raises(TrackingError, match=msg):
        _read("camera,paw,frame,x,y\n" + row + "\n")


def test_missing_paw_and_missing_file():
    pts = _read("1,front_right,0,1,1\n1,hind_right,0,2,2\n2,front_right,0,1,1\n")
    with pytest.raises(TrackingError, match="hind_right in camera 2"):
        check_complete(pts, 0, SIDES)
    with pytest.raises(TrackingError, match="not found"):
        _read("/nonexistent/init.csv")
