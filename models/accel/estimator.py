"""The static estimator of the array (2.50), (2.51), its Cramer-Rao bound, and what a
geometry can and cannot see.

* (2.50): x_hat = M y, M = (C^T C)^-1 C^T, with y = z - b (:func:`estimator`); refused
  for a rank-deficient C with the states it cannot see (:class:`GeometryError`), written from
  the null space's reduced row-echelon basis (:func:`canonical_null_basis`), which does not
  depend on the basis LAPACK returns;
* (2.51): [F; tau] = E M y (:func:`force_torque_estimator`);
* Cramer-Rao bound: for y = C x + nu with nu ~ N(0, S), any unbiased estimate has
  cov >= (C^T S^-1 C)^-1 (:func:`crb`). With equal noise on every axis (S = s^2 I) the
  least-squares M of (2.50) attains it; with unequal noise the weighted estimator
  (:func:`weighted_estimator`) does;
* :func:`geometry_figures`: condition number of the direction-only C with its angular
  columns scaled by the array's rms radius (so it has no units), and the noise gain of
  every state (how many times one axis' noise each state estimate carries).
"""

from dataclasses import dataclass

import numpy as np

from bioflight.models.accel.kinematics import STATES
from bioflight.models.ties import order_descending

__all__ = ["GeometryError", "Observability", "observability", "estimator", "estimators", "full_rank",
           "force_torque_estimator", "crb", "weighted_estimator", "geometry_figures", "GeometryFigures", "RANK_RTOL",
           "UNCERTAINTY_FACTOR", "canonical_null_basis"]

#: Singular values below RANK_RTOL times the largest count as zero (C's columns scaled as
#: in :func:`observability`).
RANK_RTOL = 1e-8
#: With a known uncertainty of C, singular values below this many times its norm count as zero.
UNCERTAINTY_FACTOR = 3.0


class GeometryError(ValueError):
    """C cannot be inverted: ``unseen`` lists the state combinations that give no reading."""

    def __init__(self, message, unseen=(), rank=None):
        super().__init__(message)
        self.unseen = list(unseen)
        self.rank = rank


def _scales(c):
    """Column scales that make C's columns comparable (unit rms); zero columns keep 1."""
    s = np.sqrt(np.mean(np.asarray(c) ** 2, axis=0))
    return np.where(s > 0, s, 1.0)


#: Entries of the row-reduced null basis below this (relative to the row's largest) are zero.
NULL_ATOL = 1e-9
#: Coefficients are written with this many significant figures.
WORD_DIGITS = 3


def canonical_null_basis(null, tol=NULL_ATOL):
    """The reduced row-echelon form of a null-space basis (rows), over the fixed state order.

    The row space, not LAPACK's choice of basis, decides the result: Gauss-Jordan elimination,
    column by column in state order, pivots on the remaining row with the largest entry in that
    column (a column whose entries all fall below ``tol`` times the largest entry is no pivot);
    each row ends with a leading 1 on its pivot state and zeros on the other pivots. Rows come
    out in the order of their pivots, leading coefficients positive (they are 1). Entries
    below ``tol`` are set to zero and the rest rounded to 12 significant figures, so that
    rounding in the last bits cannot change the words."""
    a = np.array(null, dtype=float, copy=True)
    if a.size == 0:
        return a.reshape(0, a.shape[-1] if a.ndim == 2 else 0)
    floor = tol * np.abs(a).max()
    row = 0
    for col in range(a.shape[1]):
        if row == len(a):
            break
        k = row + int(np.argmax(np.abs(a[row:, col])))
        if abs(a[k, col]) <= floor:
            continue
        a[[row, k]] = a[[k, row]]
        a[row] /= a[row, col]
        for i in range(len(a)):
            if i != row:
                a[i] -= a[i, col] * a[row]
        row += 1
    a = a[:row]
    a[np.abs(a) <= tol * np.maximum(np.abs(a).max(axis=1, keepdims=True), 1e-300)] = 0.0
    with np.errstate(divide="ignore"):
        mag = np.where(a != 0, 10.0 ** (11 - np.floor(np.log10(np.abs(a)))), 1.0)
    return np.round(a * mag) / mag


def _combination(v, states, keep=0.05):
    """A row of the canonical null basis as words, terms in state order, e.g. 'pdot - qr': the
    leading coefficient is 1 (positive); a coefficient below ``keep`` of the row's largest is
    left out; magnitudes are rounded to WORD_DIGITS figures before they are written, and a
    magnitude that rounds to 1 is not written."""
    v = np.asarray(v, dtype=float)
    big = np.abs(v).max()
    words = []
    for coef, name in zip(v, states):
        if abs(coef) < keep * big:
            continue
        mag = float(f"{abs(coef):.{WORD_DIGITS}g}")
        text = "" if mag == 1.0 else f"{mag:g} "
        words.append(("-" if coef < 0 else "+") + " " + text + name)
    text = " ".join(words)
    return text[2:] if text.startswith("+ ") else text


@dataclass
class Observability:
    rank: int
    singular_values: np.ndarray
    unseen: list          # combinations of states with no reading (words)
    unseen_states: list   # states that take part in them

    @property
    def full(self):
        return not self.unseen


def observability(c, states=STATES, uncertainty=None):
    """Rank of C (columns scaled to unit rms, so units do not decide) and what it misses.

    ``uncertainty`` (n x 12, the standard deviation of every entry, e.g. from a calibration)
    makes the rank statistical: a singular value within UNCERTAINTY_FACTOR times the norm of
    that perturbation cannot be told from zero (Weyl: no singular value moves by more than
    the norm of the perturbation)."""
    c = np.asarray(c, dtype=float)
    if c.ndim != 2 or c.shape[1] != len(states) or not np.all(np.isfinite(c)):
        raise ValueError(f"measurement matrix: expected a finite n x {len(states)} matrix, got shape {c.shape}")
    scaled = c / _scales(c)
    _, sv, vt = np.linalg.svd(scaled, full_matrices=True)
    sv_full = np.zeros(c.shape[1])
    sv_full[:len(sv)] = sv
    floor = RANK_RTOL * max(sv_full.max(), 1e-300)
    if uncertainty is not None:
        floor = max(floor, UNCERTAINTY_FACTOR * float(np.linalg.norm(np.asarray(uncertainty) / _scales(c))))
    rank = int(np.sum(sv_full > floor))
    null = canonical_null_basis(vt[rank:] / _scales(c))     # in the states' own units, RREF
    unseen = [_combination(v, states) for v in null]
    involved = [s for j, s in enumerate(states)
                if any(abs(v[j]) >= 0.05 * np.abs(v).max() for v in null)]
    return Observability(rank, sv_full, unseen, involved)


def _refuse(c, name, states, uncertainty=None):
    obs = observability(c, states, uncertainty)
    if not obs.full:
        n = c.shape[0]
        why = " (fewer than 12 axes)" if n < len(states) else ""
        raise GeometryError(f"{name}: rank {obs.rank} of {len(states)}{why}; it cannot see "
                            + "; ".join(obs.unseen), obs.unseen, obs.rank)


def estimator(c, name="measurement matrix", states=STATES, uncertainty=None):
    """M = pinv(C) of (2.50), or GeometryError naming the unseen state combinations
    (``uncertainty``: see :func:`observability`)."""
    c = np.asarray(c, dtype=float)
    _refuse(c, name, states, uncertainty)
    return np.linalg.pinv(c)


def full_rank(cs, states=STATES):
    """(...,) True where a stack of measurement matrices (..., n, 12) sees every state: the rank test
    of :func:`observability` (columns scaled to unit rms, singular values above RANK_RTOL times
    the largest), for all of them at once."""
    cs = np.asarray(cs, dtype=float)
    if cs.ndim < 2 or cs.shape[-1] != len(states) or not np.all(np.isfinite(cs)):
        raise ValueError(f"measurement matrices: expected finite (..., n, {len(states)}) arrays, got shape {cs.shape}")
    if cs.shape[-2] < len(states):
        return np.zeros(cs.shape[:-2], dtype=bool)
    scales = np.sqrt(np.mean(cs ** 2, axis=-2, keepdims=True))
    sv = np.linalg.svd(cs / np.where(scales > 0, scales, 1.0), compute_uv=False)
    return sv[..., -1] > RANK_RTOL * np.maximum(sv[..., 0], 1e-300)


def estimators(cs, name="measurement matrix", states=STATES):
    """M = pinv(C) of (2.50) for a stack of measurement matrices (..., n, 12) at once, refused as
    :func:`estimator` refuses (GeometryError naming what the first rank-deficient one cannot see)."""
    cs = np.asarray(cs, dtype=float)
    seen = full_rank(cs, states)
    for k in np.flatnonzero(~seen.reshape(-1))[:1]:
        _refuse(cs.reshape(-1, *cs.shape[-2:])[k], name, states)
    return np.linalg.pinv(cs)


def weighted_estimator(c, sigma, name="measurement matrix", states=STATES):
    """(C^T S^-1 C)^-1 C^T S^-1 for per-axis noise sigma (n,): efficient for unequal noise."""
    c = np.asarray(c, dtype=float)
    _refuse(c, name, states)
    w = 1.0 / np.asarray(sigma, dtype=float) ** 2
    return np.linalg.solve(c.T @ (w[:, None] * c), c.T * w)


def force_torque_estimator(e, c, name="measurement matrix"):
    """E M of (2.51): from unbiased readings y to [F; tau]."""
    return np.asarray(e, dtype=float) @ estimator(c, name)


def crb(c, sigma, name="measurement matrix", states=STATES):
    """The Cramer-Rao bound (C^T S^-1 C)^-1 (12 x 12) for white Gaussian reading noise of
    standard deviation ``sigma`` (a scalar, or one per axis)."""
    c = np.asarray(c, dtype=float)
    _refuse(c, name, states)
    sigma = np.broadcast_to(np.asarray(sigma, dtype=float), (c.shape[0],))
    info = c.T @ (c / sigma[:, None] ** 2)
    return np.linalg.inv(info)


@dataclass
class GeometryFigures:
    condition: float          # of the direction-only C, angular columns / rms radius
    radius_m: float           # rms distance of the axes from the reference point
    noise_gain: np.ndarray    # per state: sqrt(diag((G^T G)^-1)), G the direction-only C (units of the state
                              # per m/s^2 of reading noise)
    worst: list               # states ordered from worst seen to best, by noise gain x radius (gains
                              # equal to ties.DIGITS figures in state order)


def geometry_figures(array):
    """Condition number and per-state noise gains of a SensorArray's geometry (gains divided out)."""
    g = array.measurement_matrix() / array.kappa[:, None]
    radius = float(np.sqrt(np.mean(np.sum(array.positions ** 2, axis=1))))
    scale = np.array([1.0] * 3 + [radius] * 9)
    _refuse(g, "geometry", STATES)
    cond = float(np.linalg.cond(g / scale))
    gain = np.sqrt(np.diag(np.linalg.inv(g.T @ g)))
    order = order_descending(gain * scale)          # near-equal gains (symmetric arrays) in state order
    return GeometryFigures(cond, radius, gain, [STATES[k] for k in order])
