"""Mass properties and the matrix E(m, I) from the state vector to force and torque (2.29)-(2.34).

    [F; tau] = E x,   F = m a,   tau = I alpha + omega x (I omega)        (2.26), (2.29)

with I the inertia tensor in the sign convention of (2.28) (products of inertia enter
with a minus sign). :func:`force_torque_matrix` builds E from I by expanding the
gyroscopic term, so every entry of the printed (2.31) is derived, not transcribed.

Values. (2.32) is the CAD tensor, in 1e-6 kg m^2; (2.33) approximates it by
diag(Io, 1.27 Io, Io) with Io "~ 2985 kg m^2" -- the text drops the 1e-6
(docs/inconsistencies.md). The dissertation gives no mass: :data:`MASS_KG` is an
assumption (a DJI FlameWheel 330 with avionics, battery and the array; about 1 kg).
Mass scales the force rows of E only; no study here depends on it.
"""

import numpy as np

__all__ = ["INERTIA_2_32", "IO_2_33", "MASS_KG", "inertia_2_33", "force_torque_matrix", "force_torque"]

#: The CAD inertia tensor (2.32), kg m^2 (the text prints it in units of 1e-6 kg m^2).
INERTIA_2_32 = np.array([[2984.3, -1.915, -0.180],
                         [-1.915, 3794.8, -11.751],
                         [-0.180, -11.751, 2987.0]]) * 1e-6
#: Io of (2.33), kg m^2, with the 1e-6 the text leaves out.
IO_2_33 = 2985e-6
#: Assumed vehicle mass, kg (not stated in the dissertation).
MASS_KG = 1.0


def inertia_2_33(io=IO_2_33):
    """The approximation (2.33): diag(Io, 1.27 Io, Io)."""
    return np.diag([io, 1.27 * io, io])


def force_torque_matrix(mass, inertia):
    """E (6 x 12) of (2.31) for a mass and an inertia tensor (3 x 3, symmetric).

    Columns 0-5 are m I3 and the tensor; columns 6-11 (p^2, q^2, r^2, pq, pr, qr) are the
    coefficients of omega x (I omega), found by evaluating it at unit rates and at pairs.
    """
    inertia = np.asarray(inertia, dtype=float)
    if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12 * np.abs(inertia).max()):
        raise ValueError(f"inertia tensor: expected a symmetric 3 x 3 matrix, got {inertia.tolist()}")
    e = np.zeros((6, 12))
    e[:3, :3] = mass * np.eye(3)
    e[3:, 3:6] = inertia

    def gyro(w):
        return np.cross(w, inertia @ w)

    basis = np.eye(3)
    for k in range(3):                                   # squares: omega = unit vector
        e[3:, 6 + k] = gyro(basis[k])
    for col, (i, j) in zip(range(9, 12), ((0, 1), (0, 2), (1, 2))):   # products: polarisation
        e[3:, col] = gyro(basis[i] + basis[j]) - gyro(basis[i]) - gyro(basis[j])
    return e


def force_torque(mass, inertia, a, omega, alpha):
    """(2.26) directly: F = m a and tau = I alpha + omega x (I omega), (..., 6)."""
    inertia = np.asarray(inertia, dtype=float)
    a, omega, alpha = (np.asarray(v, dtype=float) for v in (a, omega, alpha))
    tau = alpha @ inertia.T + np.cross(omega, omega @ inertia.T)
    return np.concatenate([mass * a, tau], -1)
