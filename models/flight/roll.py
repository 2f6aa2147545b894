"""The 1-DOF roll loop of ch. 4.2.2.1 (fig. 4.22): the plant G_P = 1/s^2 (4.54), the flight
software's attitude law (4.55)/(4.56), the identified actuator-aero model G_A (4.60), and the
input sensitivity S_i (4.57) and complementary sensitivity T (4.58), each built two ways.

* :func:`loop` connects the blocks of fig. 4.22 with python-control's ``interconnect``: the
  command u = K3 (K1 (phi_r - phi) - K2 s phi), the input disturbance d_i added to u, G_A from
  the actuator command to roll acceleration, G_P to the angle (as two integrators, so that the
  derivative term reads the rate p: an improper K2 s cannot be a block). Its outputs are the closed loop's
  phi for phi_r and d_i (T and S_i) and its open loop L = G_P G_A K3 (K1 + K2 s).
* :func:`closed_loop_polynomials` writes the right-hand forms of (4.57)/(4.58) from G_A's
  polynomials: S_i = n_A / (s^2 d_A + K3 (K1 + K2 s) n_A), T = K1 K3 n_A / (the same).

The derivative K2 s acts on phi only (4.56), so T has no zero from it. Units: u in actuator
counts (LSB), p-dot in rad/s^2, phi in rad (the law's gains are the flight software's).
"""

from dataclasses import dataclass

import control as ct
import numpy as np

__all__ = ["K1", "K2", "K3", "GA_NUM", "GA_DEN", "RollLoop", "plant", "actuator", "loop",
           "closed_loop_polynomials", "characteristic_polynomial", "routh_sign_changes"]

#: (4.55): G_C1 = K1, G_C2 = K2 s, G_C3 = K3
K1, K2, K3 = 20439.0, 5638.0, 0.15
#: (4.60): G_A, actuator counts to roll acceleration
GA_NUM = (0.486, 0.403, 0.201, 0.0233)
GA_DEN = (1.0, 11.0, -45.8, -60.3, 710.0)


@dataclass
class RollLoop:
    closed: object          # python-control system, inputs (phi_r, d_i), output phi
    open_loop: object       # L = G_P G_A K3 (K1 + K2 s), SISO transfer function

    @property
    def T(self):
        return self.closed[0, 0]

    @property
    def S_i(self):
        return self.closed[0, 1]


def plant():
    """(4.54) as two integrators: roll acceleration to roll rate p and roll angle phi (p is what
    the law's derivative term reads: K2 s phi = K2 p, the gyro's rate)."""
    a = [[0.0, 0.0], [1.0, 0.0]]
    return ct.ss(a, [[1.0], [0.0]], [[1.0, 0.0], [0.0, 1.0]], [[0.0], [0.0]], inputs="pdot",
                 outputs=["p", "phi"], name="G_P")


def actuator(num=GA_NUM, den=GA_DEN):
    """(4.60): actuator command (with the disturbance) to roll acceleration."""
    return ct.tf(list(num), list(den), inputs="u_tilde", outputs="pdot", name="G_A")


def loop(k1=K1, k2=K2, k3=K3, num=GA_NUM, den=GA_DEN):
    """Fig. 4.22 by interconnection of its blocks (python-control), and its open loop."""
    gp, ga = plant(), actuator(num, den)
    c1 = ct.tf([k1], [1.0], inputs="e", outputs="c1", name="G_C1")
    c2 = ct.tf([k2], [1.0], inputs="p", outputs="c2", name="G_C2")       # K2 s phi = K2 p
    c3 = ct.tf([k3], [1.0], inputs="v", outputs="u", name="G_C3")
    err = ct.summing_junction(inputs=["phi_r", "-phi"], output="e", name="error")
    law = ct.summing_junction(inputs=["c1", "-c2"], output="v", name="law")
    dist = ct.summing_junction(inputs=["u", "d_i"], output="u_tilde", name="disturbance")
    closed = ct.interconnect([gp, ga, c1, c2, c3, err, law, dist], inputs=["phi_r", "d_i"], outputs="phi",
                             name="roll loop")
    controller = ct.tf([k3 * k2, k3 * k1], [1.0])
    open_loop = ct.series(ct.tf(list(num), list(den)), ct.tf([1.0], [1.0, 0.0, 0.0]), controller)
    return RollLoop(closed, open_loop)


def characteristic_polynomial(k1=K1, k2=K2, k3=K3, num=GA_NUM, den=GA_DEN):
    """s^2 d_A(s) + K3 (K1 + K2 s) n_A(s), highest power first."""
    left = np.polymul([1.0, 0.0, 0.0], den)
    right = np.polymul([k3 * k2, k3 * k1], num)
    return np.polyadd(left, right)


def closed_loop_polynomials(k1=K1, k2=K2, k3=K3, num=GA_NUM, den=GA_DEN):
    """(4.57)/(4.58) from the polynomials: (S_i, T) as python-control transfer functions."""
    char = characteristic_polynomial(k1, k2, k3, num, den)
    return ct.tf(list(num), list(char)), ct.tf(list(k1 * k3 * np.asarray(num)), list(char))


def routh_sign_changes(poly):
    """Sign changes in the first column of the Routh array of ``poly`` (highest power first): the
    number of its roots in the right half plane, found without computing any root. A zero in the
    first column is replaced by a small epsilon (the usual rule); raises if a whole row vanishes."""
    p = np.trim_zeros(np.asarray(poly, dtype=float), "f")
    n = len(p)
    rows = [p[0::2].copy(), p[1::2].copy()]
    width = len(rows[0])
    rows = [np.pad(r, (0, width - len(r))) for r in rows]
    eps = 1e-12 * np.max(np.abs(p))
    for _ in range(n - 2):
        a, b = rows[-2], rows[-1]
        if np.all(b == 0):
            raise ValueError("a whole row of the Routh array vanishes (roots symmetric about the origin)")
        if b[0] == 0:
            b = b.copy()
            b[0] = eps
            rows[-1] = b
        new = np.zeros(width)
        for j in range(width - 1):
            new[j] = (b[0] * a[j + 1] - a[0] * b[j + 1]) / b[0]
        rows.append(new)
    first = np.array([r[0] for r in rows[:n]])
    first = np.where(first == 0, eps, first)
    return int(np.sum(np.sign(first[1:]) != np.sign(first[:-1])))
