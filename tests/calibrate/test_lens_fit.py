"""The lens-model fit's analytic Jacobian and its warm-started leave-one-out (issue 15 point 5's speed).

The Jacobian must be the derivative of the residuals it is given for (checked
against central differences, every column, with all four terms non-zero), and a
leave-one-out refit started from the fit on all markers must land where a cold
start from the plain DLT lands.
"""
import numpy as np

from labrig.calibrate.distortion import _jacobian, fit_distorted
from labrig.geometry.distortion import distort, identity
from labrig.geometry.dlt import project
from labrig.sim.lego_scenes import LegoScene

SC = LegoScene(distortion=True, zoom=1.0)
OBJ = SC.object_points
CAM = SC.cameras()[1]


def _clicks(seed=3, noise=0.1):
    return CAM.project(OBJ) + np.random.default_rng(seed).normal(0, noise, (len(OBJ), 2))


def test_the_analytic_jacobian_is_the_derivative_of_the_distorted_projection():
    L, _ = fit_distorted(OBJ, _clicks())
    d = identity(L)
    d[3:] = [0.04, -0.3, 0.002, -0.003]
    free = [0, 1, 2, 3]
    p0 = np.r_[L, d[3:]]

    def res(p):
        dd = d.copy()
        dd[3:] = p[11:]
        return distort(project(p[:11], OBJ), dd).ravel()

    J = _jacobian(L, d, OBJ, free)
    num = np.empty_like(J)
    for i in range(len(p0)):
        h = 1e-6 * max(1.0, abs(p0[i]))
        e = np.zeros_like(p0)
        e[i] = h
        num[:, i] = (res(p0 + e) - res(p0 - e)) / (2 * h)
    scale = np.abs(num).max(axis=0)
    assert np.all(np.abs(J - num).max(axis=0) <= 1e-5 * scale + 1e-9)


def test_a_warm_started_refit_lands_where_a_cold_start_lands():
    uv = _clicks(4)
    full = fit_distorted(OBJ, uv, terms=(0,))
    u = uv.copy()
    u[7] = np.nan
    cold_L, cold_d = fit_distorted(OBJ, u, terms=(0,), d0=full[1] * np.r_[1, 1, 1, 0, 0, 0, 0])
    warm_L, warm_d = fit_distorted(OBJ, u, full[0], (0,), full[1])
    assert abs(warm_d[3] - cold_d[3]) < 1e-6
    np.testing.assert_allclose(project(warm_L, OBJ), project(cold_L, OBJ), atol=1e-4)
