"""Analytic 6-DOF motions: world position and 3-2-1 Euler angles as sums of sines, and the
exact body-frame states they imply (for simulated recordings with known truth).

World frame north-east-down; body front-right-down; R = Rz(yaw) Ry(pitch) Rx(roll)
rotates body vectors into the world. With Euler rates (phi', theta', psi'):

    p = phi' - psi' sin(theta)
    q = theta' cos(phi) + psi' sin(phi) cos(theta)
    r = -theta' sin(phi) + psi' cos(phi) cos(theta)

and their time derivatives by the product rule (:meth:`Multisine.states`). The body
acceleration is R^T x'' and gravity in the body R^T [0, 0, g].
"""

from dataclasses import dataclass

import numpy as np

from bioflight.models.accel.kinematics import G0
from bioflight.models.accel.rotation import euler_to_matrix, matrix_to_quat

__all__ = ["Multisine", "BodyStates", "hand_motion"]


@dataclass
class BodyStates:
    """Body-frame states at each sample: kinematic acceleration of the reference point ``a``,
    rates ``omega``, angular acceleration ``alpha`` and gravity ``g_body`` (all (K, 3))."""
    a: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    g_body: np.ndarray


@dataclass
class Multisine:
    """Six channels [x, y, z, roll, pitch, yaw]; channel k is sum_j A_kj sin(w_kj t + ph_kj)
    (m or rad). ``amplitude``, ``omega`` (rad/s) and ``phase`` are (6, J) arrays."""
    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    def channels(self, t, order=0):
        """The channels' ``order``-th time derivative at times t: (K, 6)."""
        t = np.asarray(t, dtype=float)[:, None, None]
        arg = self.omega * t + self.phase
        w = self.omega ** order
        deriv = [np.sin, np.cos, lambda u: -np.sin(u), lambda u: -np.cos(u)][order % 4]
        return (self.amplitude * w * deriv(arg)).sum(-1)

    def poses(self, t):
        """World positions (K, 3) and unit quaternions (K, 4), scalar first."""
        c = self.channels(t)
        return c[:, :3], matrix_to_quat(euler_to_matrix(c[:, 3], c[:, 4], c[:, 5]))

    def states(self, t, g=G0):
        c, d, dd = self.channels(t, 0), self.channels(t, 1), self.channels(t, 2)
        (f, th, ps), (fd, td, pd), (fdd, tdd, pdd) = c[:, 3:].T, d[:, 3:].T, dd[:, 3:].T
        sf, cf, st, ct = np.sin(f), np.cos(f), np.sin(th), np.cos(th)
        p = fd - pd * st
        q = td * cf + pd * sf * ct
        r = -td * sf + pd * cf * ct
        pdot = fdd - pdd * st - pd * td * ct
        qdot = tdd * cf - td * fd * sf + pdd * sf * ct + pd * fd * cf * ct - pd * td * sf * st
        rdot = -tdd * sf - td * fd * cf + pdd * cf * ct - pd * fd * sf * ct - pd * td * cf * st
        rot = euler_to_matrix(f, th, ps)
        a_body = np.einsum("kji,kj->ki", rot, dd[:, :3])
        return BodyStates(a_body, np.column_stack([p, q, r]), np.column_stack([pdot, qdot, rdot]), g * rot[:, 2, :])


def hand_motion(rng, translation_m=0.15, tilt_deg=45.0, yaw_deg=90.0, band_hz=(0.2, 2.5), sines=4):
    """A random motion like the hand-held calibration sequences of ch. 3.3: each channel a sum of
    ``sines`` sines with frequencies spread over ``band_hz`` and random phases; per-channel peak
    amplitudes about ``translation_m`` (x, y, z) and ``tilt_deg`` (roll, pitch), ``yaw_deg`` (yaw).
    The sine amplitudes fall as 1/f so the accelerations stay moderate."""
    lo, hi = band_hz
    freq = np.exp(rng.uniform(np.log(lo), np.log(hi), (6, sines)))
    weights = 1.0 / freq
    weights /= weights.sum(1, keepdims=True)
    peak = np.array([translation_m] * 3 + [np.radians(tilt_deg)] * 2 + [np.radians(yaw_deg)])[:, None]
    return Multisine(peak * weights, 2 * np.pi * freq, rng.uniform(0, 2 * np.pi, (6, sines)))
