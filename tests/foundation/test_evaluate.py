import numpy as np

from labrig.track.evaluate import accuracy, wrong_runs

SIDES = ["right", "right", "left", "left"]


def test_wrong_runs():
    assert wrong_runs(np.array([0, 1, 1, 0, 1], bool)) == [(1, 2), (4, 1)]
    assert wrong_runs(np.zeros(3, bool)) == []


def test_major_minor_and_errors():
    F = 100
    true_uv = np.zeros((F, 4, 4, 2))
    true_xyz = np.zeros((F, 4, 3))
    xy = true_uv + 1.0                                 # 1.41 px everywhere
    xy[10:20, 0, 0] += 50                              # 10 wrong frames that end: minor
    xy[40:, 2, 2] = np.nan                             # lost to the end: major
    xy[:, 0, 2] = 999                                  # other-side cells are ignored
    acc = accuracy(xy, true_xyz + 2.0, true_uv, true_xyz, SIDES)
    assert (acc.major, acc.minor, acc.frames, acc.track_frames) == (1, 1, F, 8 * F)
    assert acc.major_per_1000 == 10.0 and acc.minor_per_1000 == 10.0
    assert np.isclose(acc.median_px, np.sqrt(2)) and np.isclose(acc.median_mm, np.sqrt(12))
