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
    assert p.returncode == 1 and "no such trial file" in p.stderr and "Traceback" not in p.stderr   # data error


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


# ---------------------------------------------------------------- issue 16: --dlt, conventions, rates, grey, 16-bit
from labrig.cli import main  # noqa: E402
from labrig.geometry.dlt import camera_matrix_from_dlt, dlt_from_camera_matrix, project  # noqa: E402
from tests.export import synth  # noqa: E402

W, H = 64, 48


def _cal():
    """synth's four cameras rescaled to the 64x48 frames of these tests (labrig pixels)."""
    S = np.diag([W / synth.W, H / synth.H, 1.0])
    return np.stack([dlt_from_camera_matrix(S @ camera_matrix_from_dlt(L)) for L in synth.calibration().coefs])


def _foreign(coefs, A):
    """Coefficients for pixels (u', v', 1) ~ A (x, y, 1): built from the camera matrix, not labrig.calibrate.io."""
    return np.stack([dlt_from_camera_matrix(A @ camera_matrix_from_dlt(L)) for L in coefs])


def _write_csv(path, coefs):
    np.savetxt(path, np.asarray(coefs).T, delimiter=",", fmt="%.17g")   # no sidecar: a foreign tool's file
    return path


FLIP_1 = lambda bu, bv: np.array([[1, 0, bu], [0, -1, H + bv], [0, 0, 1.0]])   # lower-left: u = x+bu, v = H-y+bv
UL = lambda bu, bv: np.array([[1, 0, bu], [0, 1, bv], [0, 0, 1.0]])


def _same_projection(a, b, atol=1e-6):
    pts = np.array([[0.0, 0, 5], [20, -8, 2], [-25, 10, 9]])
    np.testing.assert_allclose(project(a, pts), project(b, pts), atol=atol)


@pytest.mark.parametrize("args, A", [
    (["--dlt-origin", "upper-left"], UL(0, 0)),
    (["--dlt-origin", "upper-left", "--dlt-pixel-base", "1"], UL(1, 1)),
    (["--dlt-origin", "lower-left"], FLIP_1(0, 0)),
    (["--dlt-origin", "lower-left", "--dlt-pixel-base", "1"], FLIP_1(1, 1)),
    (["--dlt-convention", "dltdv8"], UL(1, 1)),
    (["--dlt-convention", "dltdv7"], FLIP_1(1, 0)),      # exactly u = x + 1, v = H - y
    (["--dlt-convention", "argus"], FLIP_1(0, 0)),
    (["--dlt-convention", "paper"], FLIP_1(0, 0)),
])
def test_cli_import_dlt_every_origin_and_pixel_base(tmp_path, args, A):
    srcs = [str(_png_folder(tmp_path / f"c{c}", c, 3)) for c in range(4)]
    truth = _cal()
    dlt = _write_csv(tmp_path / "coefs.csv", _foreign(truth, A))
    out = tmp_path / "t.h5"
    assert main(["import", *srcs, "-o", str(out), "--rate", "100", "--dlt", str(dlt), *args, "-q"]) == 0
    with open_trial(out) as r:
        _same_projection(r.calibration.coefs, truth)
        assert r.calibration.image_size == (W, H)


def test_dltdv7_convention_is_exact():
    from labrig.calibrate.io import convention, from_labrig
    truth = _cal()
    d7 = from_labrig(truth, *convention("dltdv7")[:1], H, *convention("dltdv7")[1:])
    pts = np.array([[3.0, -4, 6], [10, 2, 1]])
    uv, uv7 = project(truth, pts), project(d7, pts)
    np.testing.assert_allclose(uv7[..., 0], uv[..., 0] + 1, atol=1e-9)
    np.testing.assert_allclose(uv7[..., 1], H - uv[..., 1], atol=1e-9)


def test_cli_import_mirror_views(tmp_path):
    srcs = [str(_png_folder(tmp_path / f"c{c}", c, 3)) for c in range(4)]
    truth = _cal()
    # the file's coefficients are for un-mirrored images; the frames of cam3 and cam4 are stored mirrored
    dlt = _write_csv(tmp_path / "coefs.csv", _foreign(truth, FLIP_1(0, 0)))
    out = tmp_path / "t.h5"
    assert main(["import", *srcs, "-o", str(out), "--dlt", str(dlt), "--dlt-convention", "paper",
                 "--mirror", "cam3,cam4", "-q"]) == 0
    mirror = np.array([[-1, 0, W - 1], [0, 1, 0], [0, 0, 1.0]])
    with open_trial(out) as r:
        _same_projection(r.calibration.coefs[:2], truth[:2])
        _same_projection(r.calibration.coefs[2:], _foreign(truth[2:], mirror))
        assert "mirrored" in r.calibration.source
    assert main(["import", *srcs, "-o", str(tmp_path / "x.h5"), "--mirror", "cam3"]) == 2   # needs --dlt
    assert main(["import", *srcs, "-o", str(tmp_path / "y.h5"), "--dlt", str(dlt), "--dlt-convention", "paper",
                 "--mirror", "cam9"]) == 1


def test_calibrate_import_convention_and_mirror(tmp_path):
    import json
    truth = _cal()
    src = _write_csv(tmp_path / "dv7.csv", _foreign(truth, FLIP_1(1, 0)))
    out = tmp_path / "cal"
    assert main(["calibrate", "import", str(src), "--convention", "dltdv7", "--size", f"{W}x{H}",
                 "--mirror", "4", "-o", str(out)]) == 0
    coefs = np.array(json.loads((out / "calibration.json").read_text())["coefs"])
    _same_projection(coefs[:3], truth[:3])
    _same_projection(coefs[3:], _foreign(truth[3:], np.array([[-1, 0, W - 1], [0, 1, 0], [0, 0, 1.0]])))
    assert main(["calibrate", "import", str(src), "--size", f"{W}x{H}", "-o", str(out)]) == 2   # no convention


def _video(path, n, fps, c=0, fourcc="MJPG"):
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (W, H))
    for i in range(n):
        vw.write(cv2.cvtColor(_img(i, c), cv2.COLOR_RGB2BGR))
    vw.release()
    return path


def test_import_uses_the_video_rate_and_reports_a_disagreement(tmp_path, caplog):
    vids = [_video(tmp_path / f"c{c}.avi", 5, 100, c) for c in range(2)]
    with open_trial(import_recording(tmp_path / "a.h5", vids)) as r:
        assert r.rate_hz == 100                         # was 250: the video's own rate was ignored
    with caplog.at_level("WARNING", logger="labrig"):
        out = import_recording(tmp_path / "b.h5", vids, rate_hz=250)
    assert "disagrees with the video frame rate" in caplog.text and "100 fps" in caplog.text
    with open_trial(out) as r:
        assert r.rate_hz == 250 and any("disagrees" in n for n in r.summary["notes"])
    odd = _video(tmp_path / "odd.avi", 5, 50, 1)
    with pytest.raises(ImportDataError, match="different frame rates"):
        import_recording(tmp_path / "c.h5", [vids[0], odd])


def _grey_video(path, frames, fps=100):
    import av
    with av.open(str(path), "w") as cont:
        st = cont.add_stream("ffv1", rate=fps)
        st.width, st.height, st.pix_fmt = frames[0].shape[1], frames[0].shape[0], "gray"
        for f in frames:
            for pkt in st.encode(av.VideoFrame.from_ndarray(f, format="gray")):
                cont.mux(pkt)
        for pkt in st.encode():
            cont.mux(pkt)
    return path


def test_raw_bayer_mosaic_in_a_grey_video_imports_with_bayer(tmp_path):
    mos = [mosaic(_img(i, 1), "RGGB") for i in range(4)]
    vid = _grey_video(tmp_path / "raw.mkv", mos)
    out = import_recording(tmp_path / "b.h5", [vid], bayer="RGGB")    # was: "has colour frames"
    with open_trial(out) as r:
        assert r.has_raw(0) and r.rate_hz == 100
        for i in range(4):
            assert np.array_equal(r.raw(0, i), mos[i])


def test_grey_video_imports_as_one_channel_per_pixel(tmp_path):
    grey = [np.full((H, W), 30 * i, np.uint8) for i in range(3)]
    from labrig.store.importer import FrameSource
    src = FrameSource(_grey_video(tmp_path / "g.mkv", grey))
    assert src.mono and src.n_frames == 3
    assert [f.shape for f in src.frames()] == [(H, W)] * 3
    with open_trial(import_recording(tmp_path / "g.h5", [src.path])) as r:
        assert np.array_equal(r.rgb(0, 2)[..., 0], grey[2]) and np.array_equal(r.rgb(0, 2)[..., 2], grey[2])


def test_16_bit_images_scale_by_their_bit_depth_with_a_message(tmp_path, caplog):
    d = tmp_path / "p16"
    d.mkdir()
    data = [(np.arange(W * H).reshape(H, W) % 4096).astype(np.uint16) for _ in range(2)]   # 12-bit data
    for i, a in enumerate(data):
        cv2.imwrite(str(d / f"f{i}.png"), a)
    with caplog.at_level("WARNING", logger="labrig"):
        out = import_recording(tmp_path / "s.h5", [d], rate_hz=100)
    assert "16-bit images" in caplog.text and ">> 4" in caplog.text     # was: >> 8 without a word
    with open_trial(out) as r:
        np.testing.assert_array_equal(r.rgb(0, 1)[..., 0], (data[1] >> 4).astype(np.uint8))
        assert any("16-bit" in n for n in r.summary["notes"])


def test_mixed_frame_sizes_warn(tmp_path, caplog):
    a = _png_folder(tmp_path / "a", 0, 2)
    b = tmp_path / "b"
    b.mkdir()
    for i in range(2):
        cv2.imwrite(str(b / f"f{i}.png"), np.zeros((32, 40, 3), np.uint8))
    with caplog.at_level("WARNING", logger="labrig"):
        import_recording(tmp_path / "m.h5", [a, b], rate_hz=100)
    assert "different frame sizes" in caplog.text and "cam2 40x32" in caplog.text
