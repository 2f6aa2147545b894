"""Body-frame states from motion-capture poses.

Positions (world NED) and unit quaternions (body to world) are smoothed by a zero-phase
Butterworth low-pass (order ``order`` run forwards and backwards: magnitude
1/(1 + (f/fc)^(2 order)), -6 dB at fc, no phase), the quaternions kept on one branch and
renormalised; then

* velocity and acceleration are fourth-order central differences (the five-point
  stencil, :func:`derivative`; its gain error is (w dt)^4 / 30, 1e-6 at 3 Hz and 200 Hz)
  of the smoothed position, rotated into the body;
* omega = 2 vec(conj(q) (x) q_dot) with q_dot the difference of the smoothed quaternion,
  alpha the difference of omega;
* gravity in the body R^T [0, 0, g].

The readings must pass through the same filters as the regressors: :func:`filtered_regressors`
forms xi (3.9) from states smoothed at PRE_FACTOR times the cutoff (flat over the readings'
band, so the products of rates and the rotation of gravity are formed from the motion as the
sensors saw it) and then low-passes xi at the cutoff; the readings take the same two low-passes.
The first and last ``edge`` samples (one period of the cutoff) are dropped: the differences
there are one-sided and the filter has not settled.

White mocap noise of sd s_x per coordinate at sampling rate fs leaves, after the filter,
an acceleration noise of about s_x sqrt(2 (2 pi)^4 fc^5 / (5 fs)) (0.05 m/s^2 for
0.1 mm, fc 10 Hz, 200 Hz); the same factor turns attitude noise (rad) into alpha noise.
"""

from functools import lru_cache

import numpy as np
from scipy.signal import butter, sosfiltfilt

from bioflight.models.accel.kinematics import G0, regressors
from bioflight.models.accel.rotation import body_rates, make_continuous, quat_to_matrix
from bioflight.models.accel.trajectory import BodyStates

__all__ = ["lowpass", "smooth_columns", "derivative", "from_poses", "edge_samples", "noise_gain",
           "filtered_regressors", "PRE_FACTOR"]

@lru_cache(maxsize=64)
def _butter_sos(order, cutoff_hz, rate_hz):
    """The filter's second-order sections, designed once per (order, cutoff, rate): a calibration
    filters hundreds of columns with a handful of filters."""
    return butter(order, cutoff_hz, fs=rate_hz, output="sos")


def lowpass(x, rate_hz, cutoff_hz, order=4):
    """Zero-phase Butterworth low-pass along axis 0 (float64 result)."""
    if not 0 < cutoff_hz < 0.5 * rate_hz:
        raise ValueError(f"smoothing cutoff {cutoff_hz:g} Hz: must lie between 0 and half the sampling rate "
                         f"({0.5 * rate_hz:g} Hz)")
    sos = _butter_sos(int(order), float(cutoff_hz), float(rate_hz)).copy()      # the cached design stays untouched
    return sosfiltfilt(sos, np.asarray(x, dtype=float), axis=0)


def edge_samples(rate_hz, cutoff_hz):
    """Samples dropped at each end: one period of the cutoff."""
    return int(np.ceil(rate_hz / cutoff_hz))


def noise_gain(rate_hz, cutoff_hz):
    """Second-derivative noise per unit of white position noise, after the low-pass (1/s^2)."""
    return float(np.sqrt(2 * (2 * np.pi) ** 4 * cutoff_hz ** 5 / (5 * rate_hz)))


def derivative(x, dt):
    """d/dt along axis 0 by the five-point stencil (one-sided np.gradient at the two ends)."""
    x = np.asarray(x, dtype=float)
    d = np.gradient(x, dt, axis=0)
    if len(x) >= 5:
        d[2:-2] = (x[:-4] - 8 * x[1:-3] + 8 * x[3:-1] - x[4:]) / (12 * dt)
    return d


#: Samples (rows times columns) :func:`smooth_columns` filters at once: the temporaries of a long
#: recording stay small, a short one goes through in one call.
BLOCK_SAMPLES = 1 << 18


def smooth_columns(x, rate_hz, cutoff_hz, step=1):
    """:func:`lowpass` on blocks of columns (each column filtered on its own, as one call would),
    then every ``step``-th sample."""
    x = np.asarray(x)
    out = np.empty((len(range(0, len(x), step)),) + x.shape[1:])
    block = max(1, BLOCK_SAMPLES // max(len(x), 1))
    for j in range(0, x.shape[1], block):
        out[:, j:j + block] = lowpass(x[:, j:j + block], rate_hz, cutoff_hz)[::step]
    return out


#: The poses are first smoothed at this multiple of the cutoff, flat over the readings' band,
#: so the products of rates and the rotations are formed from (nearly) unfiltered motion; the
#: cutoff's own low-pass then runs on the regressors and the readings alike (linear, so the
#: two sides carry exactly the same filter).
PRE_FACTOR = 2.0


def filtered_regressors(states, rate_hz, cutoff_hz):
    """(BodyStates, xi (K, 12)) through the low-pass at ``cutoff_hz``: xi of (3.9) is formed
    from the states first and then filtered column by column, so a product of rates is filtered
    as the reading's product is (the filter of a product is not the product of the filtered
    rates). The states returned are the filtered states (their linear use matches the readings)."""
    xi = regressors(states.a - states.g_body, states.omega, states.alpha)
    if cutoff_hz is None:
        return states, xi
    xi = smooth_columns(xi, rate_hz, cutoff_hz)
    out = BodyStates(*(smooth_columns(v, rate_hz, cutoff_hz) for v in (states.a, states.omega, states.alpha,
                                                                       states.g_body)))
    return out, xi


def from_poses(position, quaternion, rate_hz, cutoff_hz, g=G0, step=1):
    """BodyStates (kinematic a, omega, alpha, g_body) from poses sampled at ``rate_hz``.

    The poses are smoothed at the full rate and then thinned to every ``step``-th sample
    before they are differentiated (the smoothed motion is band-limited, so nothing is lost
    while the rate stays well above the cutoff); the states are at ``rate_hz / step``."""
    dt = step / rate_hz
    pos = smooth_columns(position, rate_hz, cutoff_hz, step)
    acc_world = derivative(derivative(pos, dt), dt)
    del pos
    q = smooth_columns(make_continuous(quaternion), rate_hz, cutoff_hz, step)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    omega = body_rates(q, derivative(q, dt))
    alpha = derivative(omega, dt)
    rot = quat_to_matrix(q)
    a_body = np.einsum("kji,kj->ki", rot, acc_world)
    return BodyStates(a_body, omega, alpha, g * rot[:, 2, :])
