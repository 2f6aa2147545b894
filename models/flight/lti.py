"""Time responses of the ch. 4 loops (a linear state space) on a uniform grid, for many samples at once.

The same discretisation as python-control's ``forced_response`` for a continuous system: the input
linear between samples (first-order hold), exact for such inputs,

    x[k+1] = Ad x[k] + Bd0 u[k] + Bd1 u[k+1],   y[k] = C x[k] + D u[k],

Ad, Bd0, Bd1 from the matrix exponential of [[A dt, B dt, 0], [0, 0, I], [0, 0, 0]]. python-control
steps that recursion one sample at a time in python; here the grid is cut into blocks of ``m`` samples:
every block is first stepped from a zero state, all blocks together (m steps), then the block starts
are chained (N/m steps) and each block's free response Ad^i x_start added. About 2 sqrt(N) array steps
instead of N; the sums are the recursion's, in another order (rounding, 1e-15 of the response for the
loops here).
"""

import math

import numpy as np
from scipy import linalg

__all__ = ["hold_matrices", "response", "impulse"]


def _arrays(sys):
    return tuple(np.atleast_2d(np.asarray(m, dtype=float)) for m in (sys.A, sys.B, sys.C, sys.D))


def hold_matrices(a, b, dt):
    """(Ad, Bd0, Bd1) of the first-order hold at step ``dt``."""
    n, m = a.shape[0], b.shape[1]
    big = np.zeros((n + 2 * m, n + 2 * m))
    big[:n, :n], big[:n, n:n + m], big[n:n + m, n + m:] = a * dt, b * dt, np.eye(m)
    e = linalg.expm(big)
    bd1 = e[:n, n + m:]
    return e[:n, :n], e[:n, n:n + m] - bd1, bd1


def _states(ad, w, x0, block):
    """x[0..N-1] of x[k+1] = Ad x[k] + w[k] (w: (N-1, n)), by blocks (module docstring)."""
    steps, n = w.shape[0] + 1, ad.shape[0]
    m = block or max(8, int(math.sqrt(steps)))
    nb = -(-(steps - 1) // m)
    wp = np.zeros((nb * m, n))
    wp[:steps - 1] = w
    wp = wp.reshape(nb, m, n)
    zero = np.zeros((nb, m + 1, n))            # each block stepped from a zero state
    adt = ad.T
    for i in range(m):
        zero[:, i + 1] = zero[:, i] @ adt + wp[:, i]
    powers = np.empty((m + 1, n, n))
    powers[0] = np.eye(n)
    for i in range(m):
        powers[i + 1] = ad @ powers[i]
    starts = np.empty((nb + 1, n))
    starts[0] = x0
    pmt = powers[m].T
    for j in range(nb):
        starts[j + 1] = starts[j] @ pmt + zero[j, m]
    x = np.einsum("ixy,jy->jix", powers[:m], starts[:nb]) + zero[:, :m]
    return np.concatenate([x.reshape(nb * m, n), starts[nb:]])[:steps]


def response(sys, t, u=None, x0=None, block=None):
    """y (outputs, len(t)) of the continuous state space ``sys`` on the uniform grid ``t`` from state
    ``x0`` (zeros) with inputs ``u`` (inputs, len(t); a 1-D array for one input; None: none), linear
    between samples."""
    a, b, c, d = _arrays(sys)
    t = np.asarray(t, dtype=float)
    steps, n = len(t), a.shape[0]
    dt = (t[-1] - t[0]) / (steps - 1)
    if not np.allclose(np.diff(t), dt):
        raise ValueError("lti.response: the time grid must be uniform")
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(n)
    if u is None:
        uu = np.zeros((b.shape[1], steps))
    else:
        uu = np.atleast_2d(np.asarray(u, dtype=float))
    if not np.any(uu):
        ad, w = linalg.expm(a * dt), np.zeros((steps - 1, n))
    else:
        ad, bd0, bd1 = hold_matrices(a, b, dt)
        w = uu[:, :-1].T @ bd0.T + uu[:, 1:].T @ bd1.T
    x = _states(ad, w, x0, block)
    return c @ x.T + d @ uu


def impulse(sys, t, input=0, block=None):
    """The response to a unit impulse at t[0] into ``input`` of ``sys`` (its state jumps to that column
    of B): y (outputs, len(t)), as python-control's ``impulse_response`` for a continuous system."""
    b = np.atleast_2d(np.asarray(sys.B, dtype=float))
    return response(sys, t, None, b[:, input], block)
