import subprocess
import sys

import cv2
import numpy as np
import pytest

from labrig.bayer import mosaic
from labrig.errors import ImportDataError
from labrig.store.importer import import_recording, natural_key
from labrig.store.trial import open_trial


def _img(i, c, h=48, w=64):
    img = np.zeros((h, w, 3), np.uint8)
    img[..., 0] = 10 * i % 256     # red encodes the frame number
    img[..., 1] = 40 * c            # green encodes the camera
    img[4:12, 4:20, 2] = 200
    return img


def _png_folder(path, c, n):
    path.mkdir()
    for i in range(n):   # frame2 must come before frame10: natural sort, not text sort
        cv2.imwrite(str(path / f"frame{i}.png"), cv2.cvtColor(_img(i, c), cv2.COLOR_RGB2BGR))
    return path


def test_natural_sort():
    names = ["frame10.png", "frame2.png", "frame1.png", "Frame3.png"]
    assert sorted(names, key=natural_key) == ["frame1.png", "frame2.png", "Frame3.png", "frame10.png"]


def test_import_png_folders_in_frame_order(tmp_path):
    srcs = [_png_folder(tmp_path / f"c{c}", c, 12) for c in range(4)]
    out = import_recording(tmp_path / "t.h5", srcs, rate_hz=200)
    with open_trial(out) as r:
        assert r.camera_names == ["cam1", "cam2", "cam3", "cam4"]
        assert [c.side for c in r.cameras] == ["right", "right", "left", "left"]
        assert r.n_frames == 12 and r.rate_hz == 200 and r.complete
        for c in range(4):
            for i in range(12):
                assert np.array_equal(r.rgb(c, i), _img(i, c))


def test_import_video(tmp_path):
    paths = []
    for c in range(2):
        p = tmp_path / f"cam{c}.avi"
        vw = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"MJPG"), 25, (64, 48))
        for i in range(15):
            vw.write(cv2.cvtColor(_img(i, c), cv2.COLOR_RGB2BGR))
        vw.release()
        paths.append(p)
    out = import_recording(tmp_path / "v.h5", paths)
    with open_trial(out) as r:
        assert r.n_frames == 15 and not r.missing(1).any()
        got = r.rgb(1, 7).astype(int)
        assert abs(got[30, 40, 0] - 70) < 8 and abs(got[30, 40, 1] - 40) < 8   # lossy codec


def test_import_bayer_mosaics_debayers_and_keeps_raw(tmp_path):
    folder = tmp_path / "raw"
    folder.mkdir()
    rgb = np.zeros((48, 64, 3), np.uint8)
    rgb[..., 0] = 200
    rgb[..., 2] = 30
    for i in range(3):
        cv2.imwrite(str(folder / f"f{i}.png"), mosaic(rgb, "RGGB"))
    out = import_recording(tmp_path / "b.h5", [folder], bayer="RGGB")
    with open_trial(out) as r:
        got = r.rgb(0, 1)[10:-10, 10:-10].reshape(-1, 3).mean(0)
        assert got[0] > 150 and got[2] < 60          # red stays red: the Bayer code is right
        assert np.array_equal(r.raw(0, 2), mosaic(rgb, "RGGB"))


def test_unequal_counts_error_unless_allow_gaps(tmp_path):
    a = _png_folder(tmp_path / "a", 0, 5)
    b = _png_folder(tmp_path / "b", 1, 3)
    with pytest.raises(ImportDataError, match="unequal frame counts.*cam1=5, cam2=3"):
        import_recording(tmp_path / "x.h5", [a, b])
    assert not (tmp_path / "x.h5").exists() and not (tmp_path / "x.h5.partial").exists()
    out = import_recording(tmp_path / "y.h5", [a, b], allow_gaps=True)
    with open_trial(out) as r:
        assert r.missing(1).tolist() == [False, False, False, True, True]
        assert not r.complete and "cam2" in r.reason


def test_bad_sources(tmp_path):
    with pytest.raises(ImportDataError, match="no such file"):
        import_recording(tmp_path / "x.h5", [tmp_path / "nothere"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ImportDataError, match="no image files"):
        import_recording(tmp_path / "x.h5", [tmp_path / "empty"])
    bad = tmp_path / "bad.avi"
    bad.write_bytes(b"garbage" * 10)
    with pytest.raises(ImportDataError, match="cannot open|no readable"):
        import_recording(tmp_path / "x.h5", [bad])
    f = _png_folder(tmp_path / "corrupt", 0, 3)
    (f / "frame1.png").write_bytes(b"\x89PNG broken")
    with pytest.raises(ImportDataError, match="frame1.png"):
        import_recording(tmp_path / "z.h5", [f])


def test_cli_import_info_ls(tmp_path):
    srcs = [str(_png_folder(tmp_path / f"c{c}", c, 4)) for c in range(2)]
    data = tmp_path / "data"
    out = data / "imported" / "imported" / "t1.h5"
    run = lambda *a: subprocess.run([sys.executable, "-m", "labrig.cli", *a], capture_output=True, text=True)
    p = run("import", *srcs, "-o", str(out), "--names", "left_a,left_b", "--rate", "100")
    assert p.returncode == 0, p.stderr
    assert "left_a" in p.stdout and "frames 4/4" in p.stdout
    p = run("info", str(out))
    assert p.returncode == 0 and "100 Hz" in p.stdout
    p = run("ls", str(data), "--csv")
    assert p.returncode == 0 and p.stdout.splitlines()[0].startswith("subject,session,trial")
    assert "untracked" in p.stdout
    p = run("info", str(tmp_path / "nope.h5"))
    assert p.returncode == 2 and "no such trial file" in p.stderr and "Traceback" not in p.stderr


def test_failed_import_says_where_its_frames_are(tmp_path):
    f = _png_folder(tmp_path / "corrupt", 0, 3)
    (f / "frame2.png").write_bytes(b"\x89PNG broken")
    with pytest.raises(ImportDataError, match=r"frame2.png.*kept in .*z\.h5.*incomplete"):
        import_recording(tmp_path / "z.h5", [f])
    with open_trial(tmp_path / "z.h5") as r:
        assert not r.complete and "frame2.png" in r.reason
        assert list(r.missing(0)) == [False, False, True]


def test_default_sides_follow_the_convention(tmp_path):
    """Cameras 1 and 2 see the right side, 3 and 4 the left, whatever the number of sources."""
    srcs = [_png_folder(tmp_path / f"c{c}", c, 2) for c in range(3)]
    with open_trial(import_recording(tmp_path / "t.h5", srcs)) as r:
        assert [c.side for c in r.cameras] == ["right", "right", "left"]
    with open_trial(import_recording(tmp_path / "t2.h5", srcs[:2])) as r:
        assert [c.side for c in r.cameras] == ["right", "right"]


def test_ls_table_is_left_aligned_and_lists_gaps(tmp_path):
    import pandas as pd

    from labrig.store.catalogue import _ranges, format_table
    assert _ranges([0, 1, 2, 5, 7, 8]) == "0-2, 5, 7-8" and _ranges([]) == ""
    assert _ranges(list(range(0, 40, 2)), limit=3) == "0, 2, 4 (+17 more runs)"
    df = pd.DataFrame([{"trial": "t1", "problems": "incomplete (camera cam2 stopped delivering)"},
                       {"trial": "long-trial-name", "problems": ""}])
    lines = format_table(df).splitlines()
    assert lines[0].startswith("trial            problems")
    assert lines[1].startswith("t1               incomplete (camera")
    assert lines[2] == "long-trial-name"
