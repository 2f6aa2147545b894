"""Signals of the identification: the high-pass filter G_HPF(s) = K s/(s + wc) and its
output-error fit against dI/dt, the state trajectories of a single-state excitation and
the random poses."""

from __future__ import annotations

import numpy as np
from scipy import optimize, signal

from bioflight.models.ocellar.identification.settings import STATES, IdentificationSettings
from bioflight.models.scene import Scene, clear_of_boxes, rotation_matrix

__all__ = ["high_pass_filter", "filter_response", "apply_high_pass", "luminance_derivative", "fit_high_pass",
           "integrate_body_rates", "state_trajectory", "sample_poses"]

# --------------------------------------------------------------------------- signals


def high_pass_filter(
    cutoff_rad_s: float, sample_rate_hz: float, gain: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Discrete ``G_HPF(s) = K s / (s + wc)`` by the pre-warped bilinear transform.

    Parameters
    ----------
    cutoff_rad_s : float
        Corner ``wc`` (rad/s); must lie below the Nyquist rate.
    sample_rate_hz : float
        Sampling rate ``fs``.
    gain : float, optional
        ``K``; default ``wc`` (unit derivative gain below the corner).

    Returns
    -------
    b, a : numpy.ndarray
        Numerator and denominator in ``z^-1``. Below ``wc`` the filter is a
        differentiator (gain ``K omega / wc``, phase +90 deg); above it the
        gain tends to ``K``. The corner is pre-warped and the numerator
        scaled with it, so the low-frequency gain ``K / wc`` is kept exactly.

    Notes
    -----
    ``g s / (s + wp)`` with ``g = K wp / wc`` and ``s = 2 fs (1 - z^-1) / (1 + z^-1)``
    is ``g 2 fs (1 - z^-1) / ((2 fs + wp) + (wp - 2 fs) z^-1)``; the coefficients are
    written out: what ``scipy.signal.bilinear`` returns, without the polynomial algebra that
    made it cost milliseconds a call.
    """
    fs = float(sample_rate_hz)
    if not 0.0 < cutoff_rad_s < np.pi * fs:
        raise ValueError("cutoff must lie between 0 and the Nyquist rate pi*fs")
    wp = 2.0 * fs * np.tan(cutoff_rad_s / (2.0 * fs))
    k = cutoff_rad_s if gain is None else float(gain)
    den = 2.0 * fs + wp
    b0 = k * wp / cutoff_rad_s * 2.0 * fs / den
    return np.array([b0, -b0]), np.array([1.0, (wp - 2.0 * fs) / den])


def filter_response(cutoff_rad_s: float, sample_rate_hz: float, omega, gain: float | None = None):
    """Frequency response of :func:`high_pass_filter` at ``omega`` (rad/s).

    Parameters
    ----------
    cutoff_rad_s, sample_rate_hz, gain
        As for :func:`high_pass_filter`.
    omega : float or array_like
        Frequencies (rad/s).

    Returns
    -------
    complex or numpy.ndarray
        ``H(exp(j omega / fs))`` of the discrete filter.
    """
    b, a = high_pass_filter(cutoff_rad_s, sample_rate_hz, gain)
    z = np.exp(-1j * np.asarray(omega, dtype=float) / sample_rate_hz)
    return np.polyval(b[::-1], z) / np.polyval(a[::-1], z)


def apply_high_pass(luminance, b, a) -> np.ndarray:
    """Filter luminance samples along axis 0, starting in steady state.

    Parameters
    ----------
    luminance : array_like, shape (T, ...)
    b, a : array_like
        Filter from :func:`high_pass_filter`.

    Returns
    -------
    numpy.ndarray, shape (T, ...)
        ``I'``; a constant input gives exactly zero.
    """
    x = np.asarray(luminance, dtype=float)
    zi = signal.lfilter_zi(b, a)
    zi = zi.reshape((-1,) + (1,) * (x.ndim - 1)) * x[0][None]
    y, _ = signal.lfilter(b, a, x, axis=0, zi=zi)
    return y


def luminance_derivative(luminance, sample_rate_hz: float) -> np.ndarray:
    """True time derivative of samples spanning a whole number of periods.

    The excitation is periodic and the analysis window holds whole periods,
    so the luminance there is one period of a periodic signal; its derivative
    is taken spectrally (exact for the band-limited interpolant of the
    samples; the Nyquist bin, whose derivative is undefined, is dropped).

    Parameters
    ----------
    luminance : array_like, shape (T, ...)
        Samples along axis 0.
    sample_rate_hz : float

    Returns
    -------
    numpy.ndarray, shape (T, ...)
        ``dI/dt`` in units of ``I`` per second.
    """
    x = np.asarray(luminance, dtype=float)
    n = x.shape[0]
    spec = np.fft.rfft(x, axis=0)
    omega = 2.0 * np.pi * np.fft.rfftfreq(n, d=1.0 / sample_rate_hz)
    factor = 1j * omega
    if n % 2 == 0:
        factor[-1] = 0.0
    return np.fft.irfft(spec * factor.reshape((-1,) + (1,) * (x.ndim - 1)), n=n, axis=0)


def fit_high_pass(luminances, derivatives, windows, sample_rate_hz: float, bounds) -> tuple[float, float]:
    """Output-error fit of ``G_HPF(s) = K s / (s + wc)`` to the true derivative.

    Minimises ``sum ||dI/dt - G_HPF I||^2`` over the analysis windows of one
    or more simulations. For a given ``wc`` the best ``K`` is linear least
    squares; ``wc`` is searched on a logarithmic grid of 33 points over
    ``bounds`` and refined by a bounded scalar search around the best point.

    Parameters
    ----------
    luminances : sequence of array_like, shape (T_k, n)
        Luminance of each simulation (warm-up included; filtered from a
        steady state as in :func:`apply_high_pass`).
    derivatives : sequence of array_like, shape (W_k, n)
        ``dI/dt`` over each analysis window.
    windows : sequence of slice
        Analysis window of each simulation.
    sample_rate_hz : float
    bounds : tuple of float
        Search interval of ``wc`` (rad/s), below the Nyquist rate.

    Returns
    -------
    K, wc : float
        The fitted gain and corner; NaN for both when the luminance does not
        change (every filter then gives ``I' = 0``).
    """
    lums = [np.asarray(x, dtype=float) for x in luminances]
    ders = [np.asarray(d, dtype=float) for d in derivatives]
    if all(np.ptp(x) == 0.0 for x in lums):
        return float("nan"), float("nan")

    def cost(log_wc):
        wc = float(np.exp(log_wc))
        b, a = high_pass_filter(wc, sample_rate_hz, gain=1.0)
        g = [apply_high_pass(x, b, a)[w] for x, w in zip(lums, windows)]
        gg = sum(float(np.sum(gk * gk)) for gk in g)
        dg = sum(float(np.sum(dk * gk)) for dk, gk in zip(ders, g))
        dd = sum(float(np.sum(dk * dk)) for dk in ders)
        k = dg / gg if gg > 0.0 else 0.0
        return dd - k * dg, k

    lo, hi = np.log(bounds[0]), np.log(bounds[1])
    grid = np.linspace(lo, hi, 33)
    values = [cost(x)[0] for x in grid]
    best = int(np.argmin(values))
    left, right = grid[max(best - 1, 0)], grid[min(best + 1, grid.size - 1)]
    found = optimize.minimize_scalar(
        lambda x: cost(x)[0], bounds=(left, right), method="bounded", options={"xatol": 1e-6}
    )
    log_wc = found.x if found.fun <= values[best] else grid[best]
    return float(cost(log_wc)[1]), float(np.exp(log_wc))


def _rodrigues(v) -> np.ndarray:
    """Rotation matrices ``exp([v]x)`` for rotation vectors ``v`` (..., 3)."""
    v = np.asarray(v, dtype=float)
    ang = np.linalg.norm(v, axis=-1)
    k = np.where(ang[..., None] > 1e-15, v / np.where(ang > 1e-15, ang, 1.0)[..., None], 0.0)
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -k[..., 2], k[..., 1]
    K[..., 1, 0], K[..., 1, 2] = k[..., 2], -k[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -k[..., 1], k[..., 0]
    s, c = np.sin(ang)[..., None, None], np.cos(ang)[..., None, None]
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def integrate_body_rates(R0, increments) -> np.ndarray:
    """Attitude from body-rate increments, ``R_{k+1} = R_k exp([d theta_k]x)``.

    Parameters
    ----------
    R0 : array_like, shape (3, 3)
        Initial body-to-world rotation.
    increments : array_like, shape (T-1, 3)
        Body-axis rotation-vector increments ``int omega dt`` over each step
        (exact when the rate axis is fixed in the body over the step).

    Returns
    -------
    numpy.ndarray, shape (T, 3, 3)
    """
    steps = _rodrigues(increments)
    out = np.empty((steps.shape[0] + 1, 3, 3))
    out[0] = R0
    for k, step in enumerate(steps):
        out[k + 1] = out[k] @ step
    return out


def state_trajectory(
    state: str,
    t,
    omega: float,
    position,
    heading: float,
    amplitude: float = 1.0,
    euler_sign: float = 1.0,
):
    """Pose history for a sine in one state, oscillating about a level pose.

    Parameters
    ----------
    state : str
        One of :data:`STATES`.
    t : array_like, shape (T,)
        Sample times (s).
    omega : float
        Excitation frequency (rad/s).
    position : array_like, shape (3,)
        Initial world position (NED).
    heading : float
        Initial yaw (rad).
    amplitude : float, optional
        Amplitude ``A`` of the sine (unit by default, as the text says).
    euler_sign : float, optional
        +1: ``phi`` and ``theta`` are the aerospace roll and pitch; -1: the
        vehicle turns the other way for the same state value.

    Returns
    -------
    x : numpy.ndarray, shape (T,)
        The excited state ``A sin(omega t)``.
    positions : numpy.ndarray, shape (T, 3)
    rotations : numpy.ndarray, shape (T, 3, 3)
        Body-to-world rotations.
    """
    t = np.asarray(t, dtype=float)
    j = STATES.index(state)
    x = amplitude * np.sin(omega * t)
    # Zero-mean integral of x: the motion oscillates symmetrically about the
    # sampled pose instead of drifting to one side of it.
    integral = -amplitude * np.cos(omega * t) / omega
    R0 = rotation_matrix(0.0, 0.0, heading)
    pos = np.tile(np.asarray(position, dtype=float), (t.size, 1))
    rot = np.tile(R0, (t.size, 1, 1))
    if j < 3:  # body velocity integrated into world position at fixed attitude
        axis = np.eye(3)[j]
        steps = np.diff(integral)[:, None] * (R0 @ axis)[None, :]
        pos = pos + integral[0] * (R0 @ axis) + np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    elif j < 6:  # body rate integrated into attitude on the rotation group
        axis = np.eye(3)[j - 3]
        start = R0 @ _rodrigues(integral[0] * axis)
        rot = integrate_body_rates(start, np.diff(integral)[:, None] * axis[None, :])
    elif state == "phi":
        rot = rotation_matrix(euler_sign * x, 0.0, heading)
    else:
        rot = rotation_matrix(0.0, euler_sign * x, heading)
    return x, pos, rot


def sample_poses(scene: Scene, settings: IdentificationSettings):
    """Random positions (clear of buildings) and headings, deterministic in the seed.

    Parameters
    ----------
    scene : Scene
    settings : IdentificationSettings

    Returns
    -------
    positions : numpy.ndarray, shape (N, 3)
    headings : numpy.ndarray, shape (N,)
    """
    rng = np.random.default_rng(settings.seed)
    chosen = []
    while len(chosen) < settings.n_positions:
        m = 4 * settings.n_positions
        r = settings.position_radius_m * np.sqrt(rng.uniform(0.0, 1.0, m))
        az = rng.uniform(0.0, 2.0 * np.pi, m)
        alt = rng.uniform(*settings.altitude_m, m)
        cand = np.column_stack([r * np.cos(az), r * np.sin(az), -alt])
        chosen.extend(cand[clear_of_boxes(scene, cand, settings.clearance_m)])
    positions = np.array(chosen[: settings.n_positions])
    headings = rng.uniform(0.0, 2.0 * np.pi, settings.n_positions)
    return positions, headings


