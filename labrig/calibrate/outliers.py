"""Wrong marker labels that plain leave-one-out cannot see: several bad markers at once.

Why this module exists: with two labels swapped, every fit that leaves one
marker out still holds the other wrong one; the noise estimate is inflated
and no single marker stands out (issue 14: exit 0, 69.7 px RMS, nothing
flagged). Here the worst-predicted marker is set aside one at a time (up to
a fifth of them); each marker set aside is then tested against the clean fit
of the rest with the same F statistic as labrig.geometry.fit.leave_one_out
(prediction error against the spread the clean fit predicts for it). Those
that fail are flagged; two flagged markers each predicted where the other was
marked are reported as a swapped pair. Also reject_unsupported: the marker finder's own
leave-one-out rejection of the balls it found.
"""
from __future__ import annotations

import numpy as np
from scipy.stats import f as f_dist

from labrig.geometry.fit import MIN_MARKERS, dlt_jacobian, fit_dlt, leave_one_out, marker_errors, rms_residual
from labrig.calibrate.lenscam import lens_supports
from labrig.errors import CalibrationError

IMPROVE = 0.8
"""A marker is set aside only when that lowers the noise estimate below 0.8x (clean
data: removing the worst of 25 lowers it by ~5-10%)."""


def _predict_error(xyz, uv, keep):
    """(L, pred errors (M,) px, sigma) of a linear fit on the markers in ``keep``."""
    u = np.where(keep[:, None], uv, np.nan)
    L = fit_dlt(xyz, u, refine=False)
    err = marker_errors(L, xyz, uv)
    return L, np.linalg.norm(err, axis=1), rms_residual(np.where(keep[:, None], err, np.nan), 11)


def find_outliers(xyz: np.ndarray, uv: np.ndarray, alpha: float = 0.01, min_px: float = 1.0) -> dict:
    """dict(flagged (M,) bool, swaps [(i, j)] 0-based, sigma_clean px)."""
    xyz = np.asarray(xyz, float)
    uv = np.asarray(uv, float)
    seen = np.all(np.isfinite(uv), axis=1)
    M, n = len(uv), int(seen.sum())
    flagged = np.zeros(M, bool)
    out = {"flagged": flagged, "swaps": [], "sigma_clean": float("nan")}
    keep = seen.copy()
    removed = []
    try:
        current = _predict_error(xyz, uv, keep)[2]
    except CalibrationError:
        return out
    for _ in range(max(2, n // 5)):
        if keep.sum() - 1 < 10:
            break
        best, best_sigma = None, np.inf
        for m in np.flatnonzero(keep):
            k = keep.copy()
            k[m] = False
            try:
                s = _predict_error(xyz, uv, k)[2]
            except CalibrationError:
                continue
            if s < best_sigma:
                best, best_sigma = m, s
        if best is None or best_sigma > IMPROVE * current:
            break                            # setting one more aside hardly helps: noise, not a wrong label
        keep[best] = False
        removed.append(best)
        current = best_sigma
    if not removed:
        return out
    try:
        L, pe, sigma = _predict_error(xyz, uv, keep)
    except CalibrationError:
        return out
    out["sigma_clean"] = sigma
    dof = 2 * int(keep.sum()) - 11
    if dof <= 0:
        return out
    J = dlt_jacobian(L, xyz)
    Jo = J[keep].reshape(-1, 11)
    A = Jo.T @ Jo
    crit = 2.0 * f_dist.ppf(1.0 - alpha / n, 2, dof)
    err = marker_errors(L, xyz, uv)
    for m in removed:
        cov = np.eye(2) + J[m] @ np.linalg.solve(A, J[m].T)
        t2 = float(err[m] @ np.linalg.solve(cov, err[m])) / max(sigma ** 2, 1e-300)
        flagged[m] = t2 > crit and pe[m] > min_px
    pred = err + uv
    tol = 3.0 * max(sigma, 0.3) + 1.0
    fl = list(np.flatnonzero(flagged))
    for a in range(len(fl)):
        for b in range(a + 1, len(fl)):
            i, j = fl[a], fl[b]
            if np.linalg.norm(pred[i] - uv[j]) < tol and np.linalg.norm(pred[j] - uv[i]) < tol:
                out["swaps"].append((int(i), int(j)))
    return out


def reject_unsupported(obj: np.ndarray, uv: np.ndarray, status: list[str]) -> None:
    """Worst first, the found balls (status "found") that leave-one-out flags
    (labrig.geometry.fit.leave_one_out: predicted by the others' camera farther than their
    spread allows) are dropped: uv NaN, status "rejected by leave-one-out". Seeds stay (the
    report flags them). A ball the DLT + k1 camera of the others puts where it was found is kept
    (labrig.calibrate.lenscam.lens_supports). For labrig.calibrate.finding; uv and status change
    in place."""
    lens_ok: set[int] = set()
    for _ in range(len(obj)):
        n = int(np.all(np.isfinite(uv), axis=1).sum())
        if n <= MIN_MARKERS + 3:
            return
        loo = leave_one_out(obj, uv)
        cand = sorted((m for m in np.flatnonzero(loo["flagged"]) if status[m] == "found" and m not in lens_ok),
                      key=lambda m: -loo["t2"][m])
        for worst in cand:
            if lens_supports(obj, uv, worst):
                lens_ok.add(int(worst))         # the lens bends it there (image edges): kept
                continue
            uv[worst], status[worst] = np.nan, "rejected by leave-one-out"
            break
        else:
            return

