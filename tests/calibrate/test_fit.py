"""DLT fitting: accuracy, noise behaviour, leave-one-out, and bad input."""
import numpy as np
import pytest

from labrig.geometry.dlt import dlt_from_camera_matrix, project
from labrig.geometry.fit import (fit_dlt, fit_dlt_linear, fit_pinhole_dlt, leave_one_out, marker_errors,
                                  rms_residual, validate_object_points)
from labrig.errors import CalibrationError
from tests.calibrate.synth import lego_object, rig_matrices

X = lego_object()
L_TRUE = np.array([dlt_from_camera_matrix(P) for P in rig_matrices()])
UV = np.swapaxes(project(L_TRUE, X), 0, 1)        # (C, M, 2)


@pytest.mark.parametrize("refine", [False, True])
def test_noise_free_reprojects_within_a_hundredth_of_a_pixel(refine):
    for c in range(len(L_TRUE)):
        L = fit_dlt(X, UV[c], refine=refine)
        assert np.abs(marker_errors(L, X, UV[c])).max() < 0.01
        probe = X.mean(axis=0) + np.array([[30.0, -20.0, 15.0], [-40.0, 10.0, 5.0]])
        assert np.abs(project(L, probe) - project(L_TRUE[c], probe)).max() < 0.01


def test_noise_residual_matches_the_noise():
    rng = np.random.default_rng(3)
    sig = []
    for trial in range(10):
        for c in range(len(L_TRUE)):
            noisy = UV[c] + rng.normal(0.0, 0.5, UV[c].shape)
            L = fit_dlt(X, noisy)
            err = marker_errors(L, X, noisy)
            assert rms_residual(err) < rms_residual(err, 11)
            sig.append(rms_residual(err, 11))
    assert 0.45 < np.mean(sig) < 0.55            # unbiased estimate of the 0.5 px noise


def test_refinement_does_not_increase_reprojection_error():
    rng = np.random.default_rng(4)
    noisy = UV[0] + rng.normal(0.0, 1.0, UV[0].shape)
    lin = rms_residual(marker_errors(fit_dlt_linear(X, noisy), X, noisy))
    ref = rms_residual(marker_errors(fit_dlt(X, noisy, refine=True), X, noisy))
    assert ref <= lin + 1e-9


def test_missing_markers_are_allowed():
    uv = UV[1].copy()
    uv[[2, 9, 17]] = np.nan
    L = fit_dlt(X, uv)
    assert np.abs(project(L, X[[2, 9, 17]]) - UV[1][[2, 9, 17]]).max() < 0.01


def test_leave_one_out_flags_a_marker_moved_by_5px():
    rng = np.random.default_rng(5)
    for c in range(len(L_TRUE)):
        for moved in (3, 12, 21):
            uv = UV[c] + rng.normal(0.0, 0.5, UV[c].shape)
            uv[moved] += np.array([3.0, 4.0])           # 5 px
            res = leave_one_out(X, uv)
            assert list(np.flatnonzero(res["flagged"])) == [moved]
            assert res["rms_drop"][moved] == np.nanmax(res["rms_drop"])


def test_leave_one_out_flags_nothing_on_clean_data():
    rng = np.random.default_rng(6)
    uv = UV[2] + rng.normal(0.0, 0.5, UV[2].shape)
    assert not leave_one_out(X, uv)["flagged"].any()


def test_pinhole_seed_predicts_from_six_markers():
    rng = np.random.default_rng(7)
    seeds = np.full_like(UV[0], np.nan)
    idx = rng.choice(25, 6, replace=False)
    seeds[idx] = UV[0][idx] + rng.normal(0.0, 1.0, (6, 2))
    L = fit_pinhole_dlt(X, seeds, (2048, 700))
    assert np.linalg.norm(project(L, X) - UV[0], axis=1).max() < 8.0


@pytest.mark.parametrize("mutate, message", [
    (lambda x, u: (x[:5], u[:5]), "at least 6"),
    (lambda x, u: (x, np.where(np.arange(25)[:, None] < 20, np.nan, u)), "only 5 markers seen"),
    (lambda x, u: (x * [1, 1, 0], u), "coplanar"),
    (lambda x, u: (np.arange(25.0)[:, None] * [1.0, 2.0, 3.0], u), "collinear"),
    (lambda x, u: (x, u[:24]), "counts must match"),
    (lambda x, u: (x, np.r_[u[:1], u[:1], u[2:]]), "same image point"),
    (lambda x, u: (x, np.c_[u[:, 0], np.where(np.arange(25) == 4, np.nan, u[:, 1])]), "only one of x, y"),
])
def test_bad_input_is_named(mutate, message):
    x, u = mutate(X.copy(), UV[0].copy())
    with pytest.raises(CalibrationError, match=message):
        fit_dlt(x, u)


def test_object_point_validation():
    with pytest.raises(CalibrationError, match="marker.* 3 contain NaN"):
        validate_object_points(np.where(np.arange(25)[:, None] == 2, np.nan, X))
    with pytest.raises(CalibrationError, match="markers 2 and 7 have the same position"):
        validate_object_points(np.r_[X[:6], X[1:2], X[7:]])
    with pytest.raises(CalibrationError, match=r"\(M, 3\)"):
        validate_object_points(X[:, :2])
