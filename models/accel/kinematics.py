"""Acceleration of a point fixed to a moving rigid body, and the linear forms of it.

Frames and units: body axes x forward, y right, z down (docs/conventions.md); SI units;
angles in rad. ``a`` is the acceleration of the body's reference point (the centre of
mass in ch. 2.2), ``omega = [p, q, r]`` the body rates, ``alpha = [pdot, qdot, rdot]``,
all in body axes.

* (2.39): a_i = a + alpha x r_i + omega x (omega x r_i) (:func:`point_acceleration`);
* (2.30): x = [ax ay az pdot qdot rdot p^2 q^2 r^2 pq pr qr] (:func:`state_vector`);
* (2.41)/(2.42): a_i = H_i x (:func:`point_matrix`);
* (3.9): a_i = [a, w_1, w_2, w_3] . [1, x_i, y_i, z_i] with W = [alpha]x + [omega]x^2 and
  w_j its columns: the regressors xi of the calibration (:func:`regressors`).

Gravity. An accelerometer senses specific force, the acceleration minus gravity,
f_i = a_i - g_b, with g_b the gravity vector in body axes (+9.81 m/s^2 along world down,
rotated into the body). The dissertation's (2.39) leaves g out. Since H_i's first three
columns are the identity, f_i = H_i x_f where x_f is the state vector with a replaced by
a - g_b (:func:`specific_state`): the array estimates the specific force of the reference
point, m (a - g_b) being the non-gravitational (thrust and aerodynamic) force.
"""

import numpy as np

__all__ = ["STATES", "STATE_UNITS", "G0", "skew", "point_acceleration", "state_vector", "point_matrix",
           "specific_state", "rate_matrix", "regressors", "gravity_body"]

#: The state vector (2.30).
STATES = ("ax", "ay", "az", "pdot", "qdot", "rdot", "p2", "q2", "r2", "pq", "pr", "qr")
STATE_UNITS = ("m/s^2",) * 3 + ("rad/s^2",) * 3 + ("rad^2/s^2",) * 6
#: Standard gravity (m/s^2).
G0 = 9.80665


def skew(v):
    """[v]x, the matrix with [v]x u = v x u; works on (..., 3)."""
    v = np.asarray(v, dtype=float)
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack([np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2)


def point_acceleration(a, omega, alpha, r):
    """(2.39) by cross products: a + alpha x r + omega x (omega x r). Broadcasts over (..., 3)."""
    a, omega, alpha, r = (np.asarray(v, dtype=float) for v in (a, omega, alpha, r))
    return a + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))


def state_vector(a, omega, alpha):
    """(2.30) from a, omega, alpha of shape (..., 3): shape (..., 12)."""
    a, omega, alpha = (np.asarray(v, dtype=float) for v in (a, omega, alpha))
    p, q, r = omega[..., 0], omega[..., 1], omega[..., 2]
    quad = np.stack([p * p, q * q, r * r, p * q, p * r, q * r], -1)
    return np.concatenate([a, alpha, quad], -1)


def specific_state(a, omega, alpha, g_body):
    """The state vector with a replaced by the specific force a - g_b: what the array sees."""
    return state_vector(np.asarray(a, dtype=float) - np.asarray(g_body, dtype=float), omega, alpha)


def point_matrix(r):
    """H_i of (2.42) for a position r = [x, y, z] (shape (3,) or (n, 3)): (3, 12) or (n, 3, 12)."""
    r = np.asarray(r, dtype=float)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    o, i = np.zeros_like(x), np.ones_like(x)
    rows = [[i, o, o, o, z, -y, o, -x, -x, y, z, o],
            [o, i, o, -z, o, x, -y, o, -y, x, o, z],
            [o, o, i, y, -x, o, -z, -z, o, o, x, y]]
    return np.stack([np.stack(row, -1) for row in rows], -2)


def rate_matrix(omega, alpha):
    """W = [alpha]x + [omega]x^2, so that alpha x r + omega x (omega x r) = W r."""
    return skew(alpha) + skew(omega) @ skew(omega)


def regressors(specific_force, omega, alpha):
    """xi of (3.9), shape (..., 12): [f, W[:, 0], W[:, 1], W[:, 2]] with f the specific force
    of the reference point (the dissertation's a; with gravity, a - g_b).

    A uniaxial reading is z_i = mu_i . xi + b_i with mu_i = kappa_i [zeta, x zeta, y zeta, z zeta]
    ((3.10)-(3.13)).
    """
    w = rate_matrix(omega, alpha)
    return np.concatenate([np.asarray(specific_force, dtype=float), w[..., :, 0], w[..., :, 1], w[..., :, 2]], -1)


def gravity_body(rotation, g=G0):
    """Gravity in body axes, R^T [0, 0, g], for body-to-world rotations R (..., 3, 3) in a
    north-east-down world."""
    rotation = np.asarray(rotation, dtype=float)
    return g * rotation[..., 2, :]
