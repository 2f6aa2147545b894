"""Fitting the band-pass model (3.3) to a measured complex frequency response.

The fit does not know the component values: it starts from Levy's linear
least-squares estimate and refines wo and the two pole frequencies by nonlinear
least squares on the complex relative error. :func:`fit_bandpass_many` fits many
responses on one frequency grid at once (the tolerance Monte Carlo's boards) by
Gauss-Newton steps taken for all of them together; it reaches the same minimum.
"""

import numpy as np
from scipy.optimize import least_squares

__all__ = ["fit_bandpass", "fit_bandpass_many"]

#: Gauss-Newton in fit_bandpass_many stops when no log-parameter moves by more than this.
STEP_TOL = 1e-12
MAX_ITERATIONS = 50


def _model(params, w):
    wo, p1, p2 = np.exp(params)
    s = 1j * w
    return -(s / wo) / ((1 + s / p1) * (1 + s / p2))


def _levy_start(w, h):
    """log(wo, p1, p2) from Levy's linearisation h (1 + a1 s + a2 s^2) = -b s."""
    s = 1j * w
    a = np.column_stack([-s, -s * h, -s**2 * h])
    weights = 1.0 / np.maximum(np.abs(h), 1e-30)
    a_w, rhs_w = a * weights[:, None], h * weights
    coef, *_ = np.linalg.lstsq(np.vstack([a_w.real, a_w.imag]),
                               np.concatenate([rhs_w.real, rhs_w.imag]), rcond=None)
    b, a1, a2 = coef
    roots = np.roots([a2, a1, 1.0])
    poles = np.sort(np.abs(roots)) if np.all(np.isfinite(roots)) and len(roots) == 2 else \
        np.array([w.min(), w.max()])
    return np.log([1.0 / abs(b), poles[0], poles[1]])


def _relative_jacobian(rel, s, p1, p2):
    """d(H/h)/d log(wo, p1, p2): -H/h, and (H/h) (s/p) / (1 + s/p) for each pole p."""
    u1, u2 = s / p1, s / p2
    return np.stack([-rel, rel * u1 / (1 + u1), rel * u2 / (1 + u2)], axis=-1)


def _result(params, w, h):
    wo, p1, p2 = np.exp(params)
    rel = _model(params, w) / h - 1.0
    return {"wo": wo, "poles": np.sort([p1, p2]), "rms_relative_error": float(np.sqrt(np.mean(np.abs(rel)**2)))}


def fit_bandpass(w, h):
    """Fit H(s) = -(s/wo) / ((1 + s/p1)(1 + s/p2)) to samples ``h`` at ``w`` (rad/s).

    Returns {'wo', 'poles' (sorted), 'rms_relative_error'}.
    """
    w, h = np.asarray(w, float), np.asarray(h, complex)
    s = 1j * w

    def residual(params):
        err = _model(params, w) / h - 1.0
        return np.concatenate([err.real, err.imag])

    def jacobian(params):
        wo, p1, p2 = np.exp(params)
        cols = _relative_jacobian(_model(params, w) / h, s, p1, p2)
        return np.vstack([cols.real, cols.imag])

    sol = least_squares(residual, _levy_start(w, h), jac=jacobian, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    return _result(sol.x, w, h)


def fit_bandpass_many(w, h):
    """:func:`fit_bandpass` of every row of ``h`` (shape (n, len(w))), on one grid ``w``.

    Each row starts from its own Levy estimate; Gauss-Newton steps (the normal equations
    of the same complex relative error) are taken for all rows together until no
    log-parameter moves by more than :data:`STEP_TOL`. A row that does not get there in
    :data:`MAX_ITERATIONS` steps is fitted by :func:`fit_bandpass` alone. Returns a list
    of :func:`fit_bandpass` answers in row order.
    """
    w = np.asarray(w, float)
    h = np.atleast_2d(np.asarray(h, complex))
    s = 1j * w
    x = np.array([_levy_start(w, row) for row in h])
    done = np.zeros(len(h), dtype=bool)
    for _ in range(MAX_ITERATIONS):
        todo = ~done
        if not todo.any():
            break
        xt, ht = x[todo], h[todo]
        wo, p1, p2 = np.exp(xt).T
        rel = -(s / wo[:, None]) / ((1 + s / p1[:, None]) * (1 + s / p2[:, None])) / ht
        jac = _relative_jacobian(rel, s, p1[:, None], p2[:, None])
        jr = np.concatenate([jac.real, jac.imag], axis=1)                 # (n, 2 len(w), 3)
        rr = np.concatenate([(rel - 1).real, (rel - 1).imag], axis=1)     # (n, 2 len(w))
        normal = np.einsum("nki,nkj->nij", jr, jr)
        grad = np.einsum("nki,nk->ni", jr, rr)
        with np.errstate(all="ignore"):
            step = -np.linalg.solve(normal, grad[..., None])[..., 0]
        ok = np.all(np.isfinite(step), axis=1)
        xt[ok] += step[ok]
        x[todo] = xt
        finished = np.zeros(len(xt), dtype=bool)
        finished[ok] = np.max(np.abs(step[ok]), axis=1) < STEP_TOL
        finished |= ~ok                       # a singular step: left to fit_bandpass below
        idx = np.flatnonzero(todo)
        done[idx[finished]] = True
        x[idx[~ok]] = np.nan
    # a row with a singular step (NaN) or still moving after MAX_ITERATIONS is fitted alone
    return [_result(params, w, row) if ok and np.all(np.isfinite(params)) else fit_bandpass(w, row)
            for row, params, ok in zip(h, x, done)]
