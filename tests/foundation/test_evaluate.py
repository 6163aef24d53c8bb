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


def test_count_error_runs_is_the_one_definition():
    """Runs shorter than 25 frames that end by themselves are minor, 25 or more major; unscored
    frames neither extend nor end a run; a run ended by a user correction is not counted."""
    from labrig.track.evaluate import count_error_runs
    w = np.zeros(100, bool)
    w[5:29] = True                      # 24 frames, ends: minor
    w[40:65] = True                     # 25 frames, ends: major
    w[90:] = True                       # open at the end
    assert count_error_runs(w) == (1, 2)
    assert count_error_runs(w, unfinished="ignore") == (1, 1)
    scored = np.ones(100, bool)
    scored[29] = False                  # the right frame after the first run is not scored...
    w2 = w.copy()
    w2[30] = True                       # ...so the run goes on to 25 frames: major
    assert count_error_runs(w2, scored, unfinished="ignore") == (0, 2)
    corrected = np.zeros(100, bool)
    corrected[65] = True                # the 25-frame run was ended by a correction
    assert count_error_runs(w, corrected=corrected, unfinished="ignore") == (1, 0)
