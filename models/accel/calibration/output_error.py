"""Output-error refinement of the calibration (ch. 3.3, after Klein and Morelli).

The linear phase fits thirteen free coefficients per axis; the model has seven,
rho = [kappa, b, gamma, beta, x, y, z]. With the body states known from motion capture, an
axis' reading depends on its own rho only, so the refinement is one small nonlinear least
squares per axis (scipy.optimize.least_squares, Levenberg-Marquardt, analytic Jacobian):

    z_i(t) = kappa zeta(gamma, beta) . (f(t) + W(t) r) + b

Standard deviations. The residuals of filtered data are coloured (the low-pass makes
neighbouring samples alike), so (J^T J)^-1 s^2 would be too small by about
sqrt(fs / 2 fc). The covariance is the sandwich (J^T J)^-1 S (J^T J)^-1 with
S = sum over lags k <= L of w_k R(k) (J_t^T J_{t+k} + J_{t+k}^T J_t), R the residual
autocovariance and w_k = 1 - k / (L + 1) (Newey-West weights, which keep S positive).

An optional prior on kappa (a datasheet gain and a relative sd, :func:`apply_prior`) is
combined with the fit as a Gaussian update; without it the gain comes from the data alone.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from bioflight.models.accel.array import direction

__all__ = ["AxisFit", "predict", "refine_axis", "apply_prior", "PARAMETERS"]

PARAMETERS = ("kappa", "bias", "azimuth", "elevation", "x", "y", "z")


@dataclass
class AxisFit:
    rho: np.ndarray          # (7,) [kappa, b, gamma, beta, x, y, z]
    sd: np.ndarray           # (7,) standard deviations
    residual_rms: float      # reading units
    evaluations: int
    cov: np.ndarray          # (7, 7)


def _body_terms(rho, xi):
    s = xi[:, :3] + rho[4] * xi[:, 3:6] + rho[5] * xi[:, 6:9] + rho[6] * xi[:, 9:12]
    return s


def predict(rho, xi):
    """Model reading of one axis for regressors xi (K, 12)."""
    rho = np.asarray(rho, dtype=float)
    return rho[0] * (_body_terms(rho, xi) @ direction(rho[2], rho[3])) + rho[1]


def _jacobian(rho, xi):
    k, _, g, b = rho[:4]
    zeta = direction(g, b)
    s = _body_terms(rho, xi)
    d_g = np.array([-np.sin(g) * np.cos(b), np.cos(g) * np.cos(b), 0.0])
    d_b = np.array([-np.cos(g) * np.sin(b), -np.sin(g) * np.sin(b), -np.cos(b)])
    cols = [s @ zeta, np.ones(len(xi)), k * (s @ d_g), k * (s @ d_b),
            k * (xi[:, 3:6] @ zeta), k * (xi[:, 6:9] @ zeta), k * (xi[:, 9:12] @ zeta)]
    return np.column_stack(cols)


def _sandwich(jac, resid, max_lag):
    """(J^T J)^-1 S (J^T J)^-1 with S = J^T A J, A the banded Toeplitz matrix of the weighted
    autocovariance (A[t, t +- k] = w_k R(k), k <= L): every lag at once, A J as each column of J
    convolved with the symmetric kernel w_|k| R(|k|)."""
    n = len(resid)
    info = jac.T @ jac
    lags = min(max_lag, n - 1)
    r = np.array([resid[:n - k] @ resid[k:] for k in range(lags + 1)]) / n
    c = (1 - np.arange(lags + 1) / (max_lag + 1)) * r
    kernel = np.concatenate([c[:0:-1], c])
    middle = jac.T @ np.column_stack([np.convolve(col, kernel)[lags:lags + n] for col in jac.T])
    scale = np.sqrt(np.diag(info))
    if not np.all(scale > 0):
        return np.full(info.shape, np.inf)
    unit = info / np.outer(scale, scale)                 # Jacobi scaling: the condition has no units
    if np.linalg.cond(unit) > 1e12:                      # a parameter the motion leaves undetermined
        return np.full(info.shape, np.inf)
    inv = np.linalg.inv(unit) / np.outer(scale, scale)
    return inv @ middle @ inv


def _canonical(rho):
    """gamma in (-pi, pi], beta in [-pi/2, pi/2], kappa > 0 (the same axis)."""
    rho = rho.copy()
    if rho[0] < 0:                       # -kappa zeta = kappa zeta(gamma + pi, -beta)
        rho[0], rho[2], rho[3] = -rho[0], rho[2] + np.pi, -rho[3]
    b = (rho[3] + np.pi) % (2 * np.pi) - np.pi
    if b > np.pi / 2:
        rho[2], b = rho[2] + np.pi, np.pi - b
    elif b < -np.pi / 2:
        rho[2], b = rho[2] + np.pi, -np.pi - b
    rho[3] = b
    rho[2] = (rho[2] + np.pi) % (2 * np.pi) - np.pi
    return rho


def refine_axis(z, xi, start, max_lag=0):
    """Refine one axis from ``start`` (7,) on readings z (K,) and regressors xi (K, 12)."""
    z = np.asarray(z, dtype=float)
    sol = least_squares(lambda rho: predict(rho, xi) - z, np.asarray(start, dtype=float),
                        jac=lambda rho: _jacobian(rho, xi), method="lm", x_scale="jac", xtol=1e-12, ftol=1e-12)
    rho = _canonical(sol.x)
    resid = z - predict(rho, xi)
    cov = _sandwich(_jacobian(rho, xi), resid, max_lag)
    return AxisFit(rho, np.sqrt(np.diag(cov)), float(np.sqrt(np.mean(resid ** 2))), int(sol.nfev), cov)


def apply_prior(fit, kappa0, rel_sd):
    """Combine a fit with a Gaussian prior kappa ~ N(kappa0, (rel_sd kappa0)^2): the update of
    the fit's Gaussian approximation (the other parameters move through their correlation with kappa).
    ``residual_rms`` stays that of the fit to the data."""
    var = (rel_sd * kappa0) ** 2
    gain = fit.cov[:, 0] / (fit.cov[0, 0] + var)
    rho = _canonical(fit.rho + gain * (kappa0 - fit.rho[0]))
    cov = fit.cov - np.outer(gain, fit.cov[0])
    return AxisFit(rho, np.sqrt(np.diag(cov)), fit.residual_rms, fit.evaluations, cov)
