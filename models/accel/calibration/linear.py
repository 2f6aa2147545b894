"""The linear phase of the calibration (3.8)-(3.16), with gravity.

Each axis' reading is regressed on the twelve regressors xi (3.9) and a constant:

    z_i(t) = mu_i . xi(t) + b_i,     mu_i = kappa_i [zeta_i, x_i zeta_i, y_i zeta_i, z_i zeta_i]

where xi's first three entries are the specific force of the reference point, a - g_b
(the text's a; a reading senses gravity, docs/inconsistencies.md). Then

* kappa_i = |mu_i,1..3|, since zeta is a unit vector (the text instead assumes the
  datasheet gain, (3.15), or solves (3.14) numerically; :func:`axis_parameters` does the
  former when given a kappa);
* beta_i = -asin(mu_i,3 / kappa_i) (3.15), gamma_i = atan2(mu_i,2, mu_i,1) (3.16);
* x_i, y_i, z_i: the least-squares ratio of the blocks mu_i,4..6, 7..9, 10..12 to
  mu_i,1..3 ((3.11)-(3.13)).
"""

import numpy as np

from bioflight.models.accel.array import SensorArray

__all__ = ["regress", "axis_parameters", "linear_phase"]


def regress(xi, z):
    """mu (n, 12) and b (n,) of (3.8) by least squares over all samples."""
    xi, z = np.asarray(xi, dtype=float), np.asarray(z, dtype=float)
    design = np.column_stack([xi, np.ones(len(xi))])
    coef, *_ = np.linalg.lstsq(design, z, rcond=None)
    return coef[:12].T, coef[12]


def axis_parameters(mu, b, kappa=None, labels=None):
    """A SensorArray from mu and b by (3.10)-(3.16); ``kappa`` fixes the gains as the text does."""
    mu = np.atleast_2d(mu)
    g = mu[:, :3]
    k = np.linalg.norm(g, axis=1) if kappa is None else np.broadcast_to(np.asarray(kappa, dtype=float), len(mu))
    elevation = -np.arcsin(np.clip(g[:, 2] / k, -1.0, 1.0))
    azimuth = np.arctan2(g[:, 1], g[:, 0])
    gg = np.sum(g * g, axis=1)
    pos = np.column_stack([np.sum(mu[:, 3 + 3 * j:6 + 3 * j] * g, axis=1) / gg for j in range(3)])
    return SensorArray(k, b, azimuth, elevation, pos, labels)


def linear_phase(xi, z, kappa=None, labels=None):
    """The linear-phase estimate of every axis: (SensorArray, mu, b)."""
    mu, b = regress(xi, z)
    return axis_parameters(mu, b, kappa, labels), mu, b
