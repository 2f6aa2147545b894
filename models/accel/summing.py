"""One op-amp that forms sum_i w_i v_i with weights of either sign: the row of an analog
estimator (ch. 1.3: a row of E M (2.51) realised as a summing network).

All voltages are taken about the reference (VS/2 on a ratiometric board). Inputs with
negative weights reach the inverting node through R_i = Rf / |w_i|; inputs with positive
weights reach the non-inverting node through R_j = Rf / w_j. With an ideal op-amp

    v_out = (1 + Rf Gn) sum_j v_j / (R_j Gp) - sum_i Rf v_i / R_i,

Gn and Gp the total conductances at the two nodes. The network is balanced, and every
positive weight is Rf / R_j too, when Rf Gp = 1 + Rf Gn: one of the two nodes gets a resistor
to the reference, Rg = Rf / |1 - (sum w+ - sum w-)| (at the non-inverting node when the sum of
the positive weights falls short of the negative ones plus one, else at the inverting node).
:func:`design` does that; :func:`weights_of` gives the weights a set of (rounded) resistors
really makes, from the general formula above, not from the design's.

E96: :func:`nearest_e96` rounds to the 1 % series.
"""

from dataclasses import dataclass

import numpy as np

__all__ = ["E96", "nearest_e96", "Network", "design", "weights_of", "weights_of_many"]

E96 = np.array([1.00, 1.02, 1.05, 1.07, 1.10, 1.13, 1.15, 1.18, 1.21, 1.24, 1.27, 1.30, 1.33, 1.37, 1.40, 1.43,
                1.47, 1.50, 1.54, 1.58, 1.62, 1.65, 1.69, 1.74, 1.78, 1.82, 1.87, 1.91, 1.96, 2.00, 2.05, 2.10,
                2.15, 2.21, 2.26, 2.32, 2.37, 2.43, 2.49, 2.55, 2.61, 2.67, 2.74, 2.80, 2.87, 2.94, 3.01, 3.09,
                3.16, 3.24, 3.32, 3.40, 3.48, 3.57, 3.65, 3.74, 3.83, 3.92, 4.02, 4.12, 4.22, 4.32, 4.42, 4.53,
                4.64, 4.75, 4.87, 4.99, 5.11, 5.23, 5.36, 5.49, 5.62, 5.76, 5.90, 6.04, 6.19, 6.34, 6.49, 6.65,
                6.81, 6.98, 7.15, 7.32, 7.50, 7.68, 7.87, 8.06, 8.25, 8.45, 8.66, 8.87, 9.09, 9.31, 9.53, 9.76])


def nearest_e96(r):
    """The E96 value nearest to r (nearest in ratio, as tolerances are relative); inf stays inf."""
    r = np.asarray(r, dtype=float)
    out = np.full(r.shape, np.inf)
    fin = np.isfinite(r) & (r > 0)
    decade = np.floor(np.log10(r[fin]))
    mant = r[fin] / 10 ** decade
    cands = np.concatenate([E96, [10.0]])
    k = np.argmin(np.abs(np.log(mant[:, None] / cands[None, :])), axis=1)
    out[fin] = cands[k] * 10 ** decade
    return out


@dataclass
class Network:
    """Resistors of one row: ``r_in`` (n,) per input (inf for an input left out), ``positive`` (n,)
    which node it goes to, ``rf`` feedback, ``rg_p``/``rg_n`` to the reference (inf: none)."""
    r_in: np.ndarray
    positive: np.ndarray
    rf: float
    rg_p: float
    rg_n: float

    def rounded(self):
        return Network(nearest_e96(self.r_in), self.positive.copy(), float(nearest_e96(self.rf)),
                       float(nearest_e96(self.rg_p)), float(nearest_e96(self.rg_n)))

    def resistors(self):
        """Every finite resistor, for counting and for a BOM."""
        return [r for r in [*self.r_in, self.rf, self.rg_p, self.rg_n] if np.isfinite(r)]


def design(weights, rf, r_max=np.inf):
    """The balanced network for ``weights`` (n,) with feedback ``rf``; inputs whose resistor would
    exceed ``r_max`` are left out (their weight is then lost, and :func:`weights_of` shows it)."""
    w = np.asarray(weights, dtype=float)
    with np.errstate(divide="ignore"):
        r = np.where(w != 0, rf / np.abs(w), np.inf)
    r = np.where(r > r_max, np.inf, r)
    kept = np.where(np.isfinite(r), w, 0.0)
    excess = kept[kept > 0].sum() - (-kept[kept < 0]).sum()
    rg_p = rg_n = np.inf
    if excess < 1:
        rg_p = rf / (1 - excess)
    elif excess > 1:
        rg_n = rf / (excess - 1)
    return Network(r, w > 0, float(rf), float(rg_p), float(rg_n))


def weights_of(net):
    """The weights an ideal op-amp makes with these resistors (the general formula)."""
    g = np.where(np.isfinite(net.r_in), 1.0 / net.r_in, 0.0)
    gp = g[net.positive].sum() + (1.0 / net.rg_p if np.isfinite(net.rg_p) else 0.0)
    gn = g[~net.positive].sum() + (1.0 / net.rg_n if np.isfinite(net.rg_n) else 0.0)
    out = np.where(net.positive, (1 + net.rf * gn) * g / gp if gp > 0 else 0.0, -net.rf * g)
    return out


def weights_of_many(r_in, positive, rf, rg_p, rg_n):
    """:func:`weights_of` for many drawn networks of one row at once: ``r_in`` (runs, n) (inf for an
    input left out), ``positive`` (n,), ``rf``, ``rg_p``, ``rg_n`` (runs,) (inf: none); (runs, n)."""
    r_in = np.asarray(r_in, dtype=float)
    positive = np.asarray(positive, dtype=bool)
    rf, rg_p, rg_n = (np.asarray(v, dtype=float) for v in (rf, rg_p, rg_n))
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.where(np.isfinite(r_in), 1.0 / r_in, 0.0)
        gp = g[:, positive].sum(axis=1) + np.where(np.isfinite(rg_p), 1.0 / rg_p, 0.0)
        gn = g[:, ~positive].sum(axis=1) + np.where(np.isfinite(rg_n), 1.0 / rg_n, 0.0)
        up = np.where(gp[:, None] > 0, (1 + rf * gn)[:, None] * g / gp[:, None], 0.0)
    return np.where(positive, up, -rf[:, None] * g)
