"""The simulation study of ch. 2.2.2 (figs. 2.9-2.11): estimate error against the number
of axes, the reading SNR and the position error of the estimator's model.

Settings of this project where the text is silent (docs/accelerometers.md):

* geometry: n uniaxial axes, positions uniform over a disc of radius ``radius`` (a
  quadrotor frame) and uniform in height over +-``height``, directions uniform on the
  sphere; the axes of a smaller array are the first n of a 36-axis pool, so the arrays
  of one geometry are nested;
* motion: every rate a sum of three sines (0.5-3 Hz), alpha its exact derivative, and
  a a sum of sines of its own -- the dissertation's "open loop motions in all 6 degrees
  of freedom". Kinematic acceleration, as in (2.39): gravity only shifts a and changes no
  error here;
* SNR (magnitude): one noise level for the whole array, sigma = rms(y) / SNR with the rms
  over every axis and sample (identical parts, so equal noise; then M of (2.50) is the
  efficient estimator and meets the Cramer-Rao bound);
* position error (2.52), (2.55): every coordinate of every Delta r_i uniform, scaled so
  that ||Delta r||_inf = eps_r ||r||_inf exactly; one draw per geometry and n, scaled for
  every eps_r (so sigma_e(eps_r) is a curve, not a scatter);
* sigma_e (2.54) as printed: sqrt(sum e^2 / (K - 1)), per state (the mean is not
  removed, so a bias from a position error counts).
"""

from dataclasses import dataclass

import numpy as np

from bioflight.models.accel.array import SensorArray
from bioflight.models.accel.estimator import crb, estimator, estimators
from bioflight.models.accel.kinematics import point_matrix, state_vector

__all__ = ["random_geometry", "multisine_motion", "standard_error", "perturb_positions", "moved_matrices", "Case",
           "run_case", "noise_grid", "position_grid", "Grid"]


def random_geometry(n, rng, radius=0.2, height=0.05, kappa=1.0):
    """n uniaxial axes placed at random over a quadrotor-sized frame (see module notes)."""
    rho = radius * np.sqrt(rng.uniform(0.05, 1.0, n))
    phi = rng.uniform(0, 2 * np.pi, n)
    pos = np.column_stack([rho * np.cos(phi), rho * np.sin(phi), rng.uniform(-height, height, n)])
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    az, el = np.arctan2(u[:, 1], u[:, 0]), -np.arcsin(u[:, 2])
    return SensorArray(np.full(n, kappa), np.zeros(n), az, el, pos)


def multisine_motion(t, rng, rate_amp=1.5, accel_amp=2.0, band_hz=(0.5, 3.0)):
    """(K, 12) kinematic state vectors of a random 6-DOF motion, alpha the exact derivative of omega."""
    t = np.asarray(t, dtype=float)[:, None]
    omega, alpha, acc = np.zeros((len(t), 3)), np.zeros((len(t), 3)), np.zeros((len(t), 3))
    for k in range(3):
        f = 2 * np.pi * rng.uniform(*band_hz, 3)
        ph = rng.uniform(0, 2 * np.pi, 3)
        amp = rate_amp / np.sqrt(3)
        omega[:, k] = (amp * np.sin(f * t + ph)).sum(1)
        alpha[:, k] = (amp * f * np.cos(f * t + ph)).sum(1)
        f2 = 2 * np.pi * rng.uniform(*band_hz, 3)
        acc[:, k] = (accel_amp / np.sqrt(3) * np.sin(f2 * t + rng.uniform(0, 2 * np.pi, 3))).sum(1)
    return state_vector(acc, omega, alpha)


def standard_error(x_true, x_hat):
    """sigma_e of (2.54) per state: sqrt(sum_k e[k]^2 / (K - 1))."""
    e = np.asarray(x_true) - np.asarray(x_hat)
    return np.sqrt(np.sum(e * e, axis=0) / (len(e) - 1))


def perturb_positions(positions, eps_r, rng):
    """r + Delta r with ||Delta r||_inf = eps_r ||r||_inf (2.52), (2.55)."""
    positions = np.asarray(positions, dtype=float)
    if eps_r == 0:
        return positions.copy()
    u = rng.uniform(-1, 1, positions.shape)
    return positions + u * (eps_r * np.abs(positions).max() / np.abs(u).max())


@dataclass
class Case:
    sigma_e: np.ndarray      # (12,) per state, (2.54)
    crb_sd: np.ndarray       # (12,) sqrt of the bound's diagonal for the true C and the noise level
    sigma: float             # reading noise standard deviation


def run_case(array, x, snr, eps_r, rng, noise=None):
    """One simulated estimate: readings y = C x (2.49) plus noise (2.53), the estimator built
    from positions off by eps_r (2.52), sigma_e (2.54) beside the Cramer-Rao bound.

    ``noise`` (K, n) of unit variance may be passed to share random numbers between cases."""
    c = array.measurement_matrix()
    y = x @ c.T
    sigma = float(np.sqrt(np.mean(y * y)) / snr)
    if noise is None:
        noise = rng.standard_normal(y.shape)
    model = SensorArray(array.kappa, array.bias, array.azimuth, array.elevation,
                        perturb_positions(array.positions, eps_r, rng))
    x_hat = (y + sigma * noise) @ estimator(model.measurement_matrix()).T
    return Case(standard_error(x, x_hat), np.sqrt(np.diag(crb(c, sigma))), sigma)


@dataclass
class Grid:
    """sigma_e and the bound over a grid: arrays (len(ns), len(values), 12), mean over geometries."""
    ns: np.ndarray
    values: np.ndarray       # SNR (noise grid) or eps_r (position grid)
    sigma_e: np.ndarray
    crb_sd: np.ndarray
    spread: np.ndarray       # standard deviation over geometries of sigma_e
    ratio: np.ndarray        # mean over geometries of sigma_e / bound (relative se 1/sqrt(2 K G) on noise)
    n_geometries: int
    samples: int
    per_geometry: np.ndarray = None     # (G, len(ns), len(values), 12) sigma_e of each geometry
    per_geometry_crb: np.ndarray = None


def moved_matrices(sub, eps, seed, g, i):
    """C of the estimator's model for every eps_r (len(eps), n, 12): the positions of ``sub`` off by
    one draw per geometry g and size index i (seeded [seed, g, i]), scaled for each eps_r as
    :func:`perturb_positions` scales it (2.52), (2.55)."""
    pos = sub.positions
    eps = np.asarray(eps, dtype=float)
    u = np.random.default_rng([seed, g, i]).uniform(-1, 1, pos.shape)
    moved = pos[None] + u[None] * (eps[:, None, None] * np.abs(pos).max() / np.abs(u).max())
    moved[eps == 0] = pos
    return np.einsum("ni,vnij->vnj", sub.gain_directions(), point_matrix(moved))


def _sums_of_squares(gram_x, a, gram_nu, c, m, sigma):
    """sum_k e_k^2 per state (V, 12) of e = x - (C x + sigma nu) M^T over K samples, from sums
    over the samples taken once per geometry: X = x^T x (12, 12), A = nu^T x (V, n, 12) and
    N = nu^T nu (V, n, n), with r0 = x Q, Q = I - C^T M^T:

        sum e^2 = diag(Q^T X Q) - 2 sigma diag(M A Q) + sigma^2 diag(M N M^T)

    ``m`` (12, n) or one per column (V, 12, n), ``sigma`` (V,)."""
    m = np.broadcast_to(m, (len(sigma),) + np.shape(m)[-2:])
    q = np.eye(12) - np.swapaxes(m @ c, 1, 2)                          # (V, 12, 12)
    bias = np.einsum("vij,ik,vkj->vj", q, gram_x, q)                   # diag(Q^T X Q)
    cross = np.einsum("vsi,vis->vs", m, a @ q)                         # diag(M A Q)
    quad = np.einsum("vsi,vij,vsj->vs", m, gram_nu, m)                 # diag(M N M^T)
    return bias - 2 * sigma[:, None] * cross + sigma[:, None] ** 2 * quad


def _grid(ns, values, kind, n_geometries, samples, seed, snr=50.0, duration_s=10.0):
    """The same draws and cases as :func:`run_case` column by column, evaluated through sums over
    the samples (:func:`_sums_of_squares`): the motion's and the noise's second moments once per
    geometry, then every size and column from 12 x 12 and n x n matrices."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, duration_s, samples)
    values = np.asarray(values, dtype=float)
    out = np.zeros((n_geometries, len(ns), len(values), 12))
    bound = np.zeros_like(out)
    for g in range(n_geometries):
        pool = random_geometry(max(ns), rng)
        x = multisine_motion(t, rng)
        noise = rng.standard_normal((len(values), samples, max(ns)))      # its own draw for every column
        gram_x = x.T @ x
        a_all = np.swapaxes(noise, 1, 2) @ x                               # (V, N, 12)
        n_all = np.swapaxes(noise, 1, 2) @ noise                           # (V, N, N)
        for i, n in enumerate(ns):
            sub = pool.subset(np.arange(n))
            c = sub.measurement_matrix()
            rms = float(np.sqrt(np.sum(c * (c @ gram_x)) / (samples * n)))    # rms of y = C x
            sigma = rms / values if kind == "snr" else np.full(len(values), rms / snr)
            m_true = estimator(c)
            m = m_true if kind == "snr" else estimators(moved_matrices(sub, values, seed, g, i))
            sq = _sums_of_squares(gram_x, a_all[:, :n], n_all[:, :n, :n], c, m, sigma)
            out[g, i] = np.sqrt(np.maximum(sq, 0.0) / (samples - 1))
            # the bound sigma^2 (C^T C)^-1 = sigma^2 M M^T for the true C's M = pinv(C)
            bound[g, i] = sigma[:, None] * np.sqrt(np.sum(m_true ** 2, axis=1))[None, :]
    return Grid(np.asarray(ns), values, out.mean(0), bound.mean(0), out.std(0, ddof=1),
                (out / bound).mean(0), n_geometries, samples, out, bound)


def noise_grid(ns, snrs, n_geometries=20, samples=2000, seed=2015):
    """Fig. 2.10: sigma_e over the number of axes and the SNR, no position error."""
    return _grid(ns, snrs, "snr", n_geometries, samples, seed)


def position_grid(ns, eps, snr=50.0, n_geometries=20, samples=2000, seed=2016):
    """Fig. 2.11: sigma_e over the number of axes and the position-error fraction, at SNR 50."""
    return _grid(ns, eps, "eps", n_geometries, samples, seed, snr=snr)
