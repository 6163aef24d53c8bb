"""DLT maths: decomposition into K, R, t and reconstruction."""
import numpy as np
import pytest

from labrig.geometry.dlt import camera_center, decompose_dlt, dlt_from_camera_matrix, project, reconstruct
from tests.calibrate.synth import camera_matrix, lego_object, rig_matrices


@pytest.mark.parametrize("skew", [0.0, 3.0])
def test_decompose_recovers_k_r_t(skew):
    P, K, R, t = camera_matrix(f=1500.0, center=(10.0, -300.0, 90.0), cx=1000.0, cy=330.0, skew=skew)
    for scale in (1.0, -2.5):                    # any scale of P, even negative
        Kd, Rd, td = decompose_dlt(dlt_from_camera_matrix(scale * P))
        np.testing.assert_allclose(Kd, K, rtol=1e-9, atol=1e-7)
        np.testing.assert_allclose(Rd, R, atol=1e-10)
        np.testing.assert_allclose(td, t, rtol=1e-9, atol=1e-7)
    np.testing.assert_allclose(camera_center(dlt_from_camera_matrix(P)), [10.0, -300.0, 90.0], atol=1e-8)


def test_reconstruct_exact_and_residual():
    L = np.array([dlt_from_camera_matrix(P) for P in rig_matrices()])
    X = lego_object()
    uv = project(L, X)
    xyz, res, rep = reconstruct(L, uv)
    np.testing.assert_allclose(xyz, X, atol=1e-8)
    assert np.nanmax(res) < 1e-6
    uv2 = uv.copy()
    uv2[:, 2:] = np.nan                           # only two cameras
    uv2[0, 0, 0] += 2.0
    xyz2, res2, rep2 = reconstruct(L, uv2)
    assert np.isnan(rep2[:, 2:]).all()
    # with n = 2 cameras: residual = sqrt(SSE / (2*2 - 3)) = sqrt(SSE)
    np.testing.assert_allclose(res2[0], np.sqrt(np.nansum(rep2[0] ** 2)))
    assert res2[0] > 0.1
    uv3 = uv.copy()
    uv3[4, 1:] = np.nan
    assert np.isnan(reconstruct(L, uv3)[0][4]).all()   # seen by one camera only
