"""Point 5 of issue 15: the lens-distortion model, chosen by leave-one-out, used to project and reconstruct."""
import numpy as np

from labrig.calibrate.distortion import choose_model
from labrig.geometry.distortion import distort, identity, undistort
from labrig.geometry.dlt import project
from labrig.geometry.fit import fit_dlt
from labrig.geometry.calibration import RigCalibration
from labrig.calibrate.rig import calibrate_rig
from labrig.sim.lego_scenes import LegoScene

SC = LegoScene(distortion=True, zoom=1.0)
OBJ = SC.object_points
CAMS = SC.cameras()
TRUE = np.stack([c.project(OBJ) for c in CAMS])                 # (C, M, 2) with the lens
GRID = np.stack(np.meshgrid(np.linspace(-90, 90, 7), np.linspace(-30, 30, 3), np.linspace(0, 40, 3)),
                -1).reshape(-1, 3)


def test_distort_and_undistort_invert():
    d = identity(CAMS[0].dlt)
    d[3:] = [-0.05, 0.1, 0.001, -0.002]
    uv = np.random.default_rng(0).uniform([0, 0], [2048, 700], (50, 2))
    np.testing.assert_allclose(undistort(distort(uv, d), d), uv, atol=1e-6)


def test_distortion_is_chosen_and_used_for_projection_and_reconstruction():
    noisy = TRUE + np.random.default_rng(1).normal(0, 0.05, TRUE.shape)
    cal, fits = calibrate_rig(OBJ, noisy, [c.name for c in CAMS], (2048, 700))
    plain, _ = calibrate_rig(OBJ, noisy, [c.name for c in CAMS], (2048, 700), distortion=False)
    assert cal.distorted and not plain.distorted
    assert sum(f.distortion is not None for f in fits) >= 3
    exact = np.stack([c.project(GRID) for c in CAMS], axis=1)             # (N, C, 2)
    e_model = np.sqrt(np.mean(np.sum((cal.project(GRID) - exact) ** 2, -1)))
    e_plain = np.sqrt(np.mean(np.sum((plain.project(GRID) - exact) ** 2, -1)))
    assert e_model < 0.6 * e_plain
    xyz_model = cal.reconstruct(exact)[0]
    xyz_plain = plain.reconstruct(exact)[0]
    assert np.abs(xyz_model - GRID).max() < 0.6 * np.abs(xyz_plain - GRID).max()
    back = RigCalibration.from_json(cal.to_json())                        # stored and read back
    np.testing.assert_allclose(back.project(GRID), cal.project(GRID))


def test_plain_dlt_stays_plain():
    ideal = np.stack([project(c.dlt, OBJ) for c in CAMS])
    noisy = ideal + np.random.default_rng(2).normal(0, 0.2, ideal.shape)
    L, d, info = choose_model(OBJ, noisy[0])
    assert d is None
    cal = RigCalibration(coefs=np.array([c.dlt for c in CAMS]), camera_names=[c.name for c in CAMS],
                         image_size=(2048, 700))
    assert "distortion" in cal.to_dict() and cal.to_dict()["distortion"] is None
    assert RigCalibration.from_json(cal.to_json()).distortion is None


def test_anipose_export_carries_the_distortion():
    from labrig.calibrate.anipose import anipose_export_error, anipose_toml

    noisy = TRUE + np.random.default_rng(3).normal(0, 0.05, TRUE.shape)
    cal, _ = calibrate_rig(OBJ, noisy, [c.name for c in CAMS], (2048, 700))
    assert cal.distorted
    text = anipose_toml(cal)
    assert "distortions = [ 0.0, 0.0, 0.0, 0.0, 0.0,]" not in text
    err = anipose_export_error(cal, GRID)
    zero = cal.subset(cal.camera_names)
    zero.distortion = None                      # what a zero-distortion export would do
    assert err.max() < 0.5 * np.abs(cal.project(GRID) - zero.project(GRID)).max()


def test_lens_model_does_not_bend_the_paw_volume():
    """Issue 15 part 5: fitting k1, k2, p1, p2 freely on the markers of a small object gave k2 ~30x
    too large, which LOO on the markers does not see but which bends the paw volume outside them
    (the model was worse there than the plain DLT). Nested models (k1, then k2, then p1 p2) fix it."""
    from labrig.sim.lego_scenes import random_scene

    grid = np.stack(np.meshgrid(np.linspace(-90, 90, 10), np.linspace(-30, 30, 5), np.linspace(0, 40, 5)),
                    -1).reshape(-1, 3)
    plain, model = [], []
    for seed in (3,):                                 # a tuning scene (< HELD_OUT_FROM)
        sc = random_scene(seed, distortion=True)
        rng = np.random.default_rng(seed)
        for c, cam in enumerate(sc.cameras()):
            t = sc.truth(c)
            uv = np.where(t["full"][:, None], t["uv"] + rng.normal(0, 0.3, (25, 2)), np.nan)
            exact = cam.project(grid)
            L, d, info = choose_model(sc.object_points, uv)
            plain.append(np.sqrt(np.mean(np.sum((project(fit_dlt(sc.object_points, uv), grid) - exact) ** 2, -1))))
            p = project(L, grid) if d is None else distort(project(L, grid), d)
            model.append(np.sqrt(np.mean(np.sum((p - exact) ** 2, -1))))
            assert d is None or abs(d[4]) < 0.5, d               # no runaway k2
    assert np.mean(model) < 0.75 * np.mean(plain), (np.mean(model), np.mean(plain))
