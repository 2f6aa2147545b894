"""Analytic model of an ocellar rate sensor (dissertation eqs. 2.1-2.9).

An ocellus is reduced to a fixed unit pointing direction ``e_i`` in the body
frame (x forward, y right, z down). The environment's luminance field ``f`` is
projected on the unit viewing sphere; its gradient at the pointing direction is
``grad f``. When the body turns at ``omega = [p, q, r]`` the ocellus sweeps over
the field and its luminance changes at

    dI_i/dt = (e_i x grad f) . omega                                     (2.1)

Under the simplifying assumptions of the dissertation the gradient follows the
meridians toward the zenith (body -z) with constant magnitude ``k`` (2.2); the
rate is then blind to yaw (2.3) and the rows of the measurement matrix are the
horizontal vectors ``e_i x grad f``.

What belongs here: ocellus geometry (the standard three- and four-ocellus
configurations, their mirror symmetries), the luminance-rate model, the
measurement matrix ``C`` for ``x = [p, q]`` (or ``[p, q, r]``), the
least-squares estimation matrix ``M = pinv(C)`` and the common-mode channel.
No rendering, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "ZENITH",
    "OcellarConfiguration",
    "Symmetry",
    "THREE_OCELLI",
    "FOUR_OCELLI",
    "meridian_gradient",
    "rate_matrix",
    "luminance_rate",
    "measurement_matrix",
    "estimation_matrix",
    "common_mode_vector",
    "mirror_symmetries",
    "distinct_directions",
]

#: Unit vector toward the zenith in body axes when the body is level (z is down).
ZENITH = np.array([0.0, 0.0, -1.0])


def _as_unit_rows(directions) -> np.ndarray:
    """Return ``directions`` as an (n, 3) float array of unit rows."""
    d = np.atleast_2d(np.asarray(directions, dtype=float))
    if d.ndim != 2 or d.shape[1] != 3:
        raise ValueError(f"directions must have shape (n, 3), got {d.shape}")
    norms = np.linalg.norm(d, axis=1)
    if np.any(norms < 1e-12) or not np.all(np.isfinite(norms)):
        raise ValueError("every pointing direction must be a finite non-zero vector")
    return d / norms[:, None]


@dataclass(frozen=True, eq=False)
class OcellarConfiguration:
    """A named set of ocelli and their body-frame pointing directions.

    Parameters
    ----------
    name : str
        Name used in messages and reports.
    directions : array_like, shape (n, 3)
        Pointing directions in body axes (x forward, y right, z down). They are
        normalised to unit length.
    labels : tuple of str
        One label per ocellus, in row order of the measurement matrix.

    Attributes
    ----------
    n : int
        Number of ocelli.
    """

    name: str
    directions: np.ndarray
    labels: tuple[str, ...]
    n: int = field(init=False)

    def __post_init__(self):
        d = _as_unit_rows(self.directions)
        d.setflags(write=False)
        labels = tuple(str(s) for s in self.labels)
        if len(labels) != d.shape[0]:
            raise ValueError(
                f"configuration '{self.name}': {len(labels)} labels for "
                f"{d.shape[0]} directions"
            )
        object.__setattr__(self, "directions", d)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "n", d.shape[0])


#: Dissertation's sensor (2.4): rows [median, right, left] along +x, +y, -y.
THREE_OCELLI = OcellarConfiguration(
    name="three-ocellus (dissertation)",
    directions=[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]],
    labels=("median", "right", "left"),
)

#: Axisymmetric board: rows [fwd, aft, right, left] along +x, -x, +y, -y.
FOUR_OCELLI = OcellarConfiguration(
    name="four-ocellus (axisymmetric board)",
    directions=[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]],
    labels=("fwd", "aft", "right", "left"),
)


def meridian_gradient(directions, k: float = 1.0, zenith=ZENITH) -> np.ndarray:
    """Luminance gradient along the meridians toward the zenith, magnitude ``k``.

    This is the field of assumptions (2.2)-(2.3): at each viewing direction the
    gradient is tangent to the unit sphere, points toward the zenith and has
    constant norm ``k``.

    Parameters
    ----------
    directions : array_like, shape (n, 3)
        Unit viewing directions.
    k : float, optional
        Gradient magnitude (luminance per radian).
    zenith : array_like, shape (3,), optional
        Direction of maximum luminance in the same axes (default body -z).

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        Gradient vectors. At the zenith and nadir the meridian direction is
        undefined and the field is stationary, so the gradient returned there
        is zero.
    """
    e = _as_unit_rows(directions)
    z = np.asarray(zenith, dtype=float)
    z = z / np.linalg.norm(z)
    tangent = z[None, :] - (e @ z)[:, None] * e
    norm = np.linalg.norm(tangent, axis=1)
    out = np.zeros_like(e)
    ok = norm > 1e-12
    out[ok] = k * tangent[ok] / norm[ok, None]
    return out


def rate_matrix(directions, gradient) -> np.ndarray:
    """Matrix mapping body rates ``[p, q, r]`` to luminance rates, eq. (2.1).

    Parameters
    ----------
    directions : array_like, shape (n, 3)
        Unit pointing directions ``e_i``.
    gradient : array_like, shape (3,) or (n, 3)
        Luminance gradient, one vector shared by all ocelli or one per ocellus.

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        Row ``i`` is ``e_i x grad f_i``.
    """
    e = _as_unit_rows(directions)
    g = np.broadcast_to(np.asarray(gradient, dtype=float), e.shape)
    return np.cross(e, g)


def luminance_rate(directions, gradient, omega) -> np.ndarray:
    """Luminance rate of each ocellus, ``dI_i/dt = (e_i x grad f) . omega`` (2.1).

    Parameters
    ----------
    directions : array_like, shape (n, 3)
        Unit pointing directions.
    gradient : array_like, shape (3,) or (n, 3)
        Luminance gradient at each pointing direction.
    omega : array_like, shape (3,) or (..., 3)
        Body rates ``[p, q, r]`` in rad/s.

    Returns
    -------
    numpy.ndarray, shape (n,) or (..., n)
        Luminance rates.
    """
    w = np.asarray(omega, dtype=float)
    return w @ rate_matrix(directions, gradient).T


def measurement_matrix(
    configuration: OcellarConfiguration,
    k: float = 1.0,
    gradient=None,
    include_yaw: bool = False,
) -> np.ndarray:
    """Analytic measurement matrix ``C`` of (2.5) for any configuration.

    Parameters
    ----------
    configuration : OcellarConfiguration
        Ocelli directions and row order.
    k : float, optional
        Gradient magnitude used when ``gradient`` is None.
    gradient : array_like, shape (3,) or (n, 3), optional
        Explicit gradient; default :func:`meridian_gradient` with magnitude ``k``.
    include_yaw : bool, optional
        If True return the (n, 3) matrix for ``[p, q, r]``; otherwise the
        (n, 2) matrix for ``x = [p, q]``.

    Returns
    -------
    numpy.ndarray
        ``C`` with one row per ocellus in ``configuration.labels`` order.
    """
    e = configuration.directions
    g = meridian_gradient(e, k) if gradient is None else gradient
    c = rate_matrix(e, g)
    return c if include_yaw else c[:, :2]


def estimation_matrix(C, configuration=None, rtol: float = 1e-9) -> np.ndarray:
    """Least-squares estimation matrix ``M = (C^T C)^-1 C^T = pinv(C)``, (2.8).

    Parameters
    ----------
    C : array_like, shape (n_outputs, n_states)
        Measurement matrix.
    configuration : OcellarConfiguration or str, optional
        Used only to name the configuration in the error message.
    rtol : float, optional
        Singular values below ``rtol * max(singular value)`` count as zero.

    Returns
    -------
    numpy.ndarray, shape (n_states, n_outputs)
        ``M`` with ``M @ C = I``.

    Raises
    ------
    ValueError
        If ``C`` does not have full column rank, i.e. the ocelli cannot
        separate the states (for example all ocelli parallel).
    """
    c = np.asarray(C, dtype=float)
    if c.ndim != 2:
        raise ValueError(f"C must be a 2-D matrix, got shape {c.shape}")
    if isinstance(configuration, OcellarConfiguration):
        name = configuration.name
    else:
        name = configuration if configuration is not None else "<unnamed>"
    if not np.all(np.isfinite(c)):
        raise ValueError(f"measurement matrix of configuration '{name}' is not finite")
    sv = np.linalg.svd(c, compute_uv=False)
    rank = int(np.sum(sv > rtol * sv.max())) if sv.size and sv.max() > 0 else 0
    if rank < c.shape[1]:
        raise ValueError(
            f"measurement matrix of configuration '{name}' is rank deficient "
            f"(rank {rank} < {c.shape[1]} states): these ocellus directions cannot "
            "separate the states (e.g. all ocelli parallel), so no estimation "
            "matrix M exists"
        )
    return np.linalg.pinv(c)


def common_mode_vector(configuration: OcellarConfiguration) -> np.ndarray:
    """Weights of the common-mode (sum) channel ``y_cm = sum_i y_i``.

    Parameters
    ----------
    configuration : OcellarConfiguration

    Returns
    -------
    numpy.ndarray, shape (n,)
        All ones. The sum collects what all ocelli share, e.g. heave ``w`` and
        whole-scene flicker. When the ocelli come in opposite pairs (the
        four-ocellus board) ``C^T 1 = 0`` and ``M @ 1 = 0``: the estimator
        rejects the common mode. The three-ocellus sensor does not: its pitch
        estimate is the median ocellus alone, so ``M @ 1 = [0, 1/k]`` and any
        common-mode luminance change is read as pitch rate.
    """
    return np.ones(configuration.n)


def distinct_directions(configurations, atol: float = 1e-12):
    """The pointing directions of several configurations, each shared direction once.

    Used to render an ocellus that two configurations share (the forward and side
    ocelli of the three- and four-ocellus sensors) once for both.

    Parameters
    ----------
    configurations : sequence of OcellarConfiguration
    atol : float, optional
        Directions closer than this (componentwise) are one.

    Returns
    -------
    directions : numpy.ndarray, shape (m, 3)
        In order of first appearance.
    rows : list of list of int
        For each configuration, the row of ``directions`` of each of its ocelli.
    """
    unique: list[np.ndarray] = []
    rows = []
    for cfg in configurations:
        idx = []
        for e in cfg.directions:
            match = [k for k, u in enumerate(unique) if np.allclose(u, e, rtol=0.0, atol=atol)]
            if not match:
                unique.append(e)
                match = [len(unique) - 1]
            idx.append(match[0])
        rows.append(idx)
    return np.array(unique).reshape(-1, 3), rows


@dataclass(frozen=True, eq=False)
class Symmetry:
    """A vertical-plane mirror (or product of mirrors) mapping the ocelli onto themselves.

    Attributes
    ----------
    name : str
        Description of the operation.
    matrix : numpy.ndarray, shape (3, 3)
        Orthogonal body-axis transform ``O`` (it keeps z).
    permutation : numpy.ndarray of int, shape (n,)
        ``O @ e_i == e_{permutation[i]}``.
    """

    name: str
    matrix: np.ndarray
    permutation: np.ndarray


def mirror_symmetries(configuration: OcellarConfiguration, atol: float = 1e-9) -> tuple[Symmetry, ...]:
    """Group generated by the vertical body mirrors the configuration admits.

    The candidates are the x-z plane mirror (y -> -y, left/right) and the y-z
    plane mirror (x -> -x, fore/aft). A candidate is kept if it maps the set of
    pointing directions onto itself; the returned tuple is the closed group
    (identity first).

    Parameters
    ----------
    configuration : OcellarConfiguration
    atol : float, optional
        Tolerance for matching directions.

    Returns
    -------
    tuple of Symmetry
    """
    e = configuration.directions

    def perm_of(o):
        mapped = e @ o.T
        dist = np.linalg.norm(mapped[:, None, :] - e[None, :, :], axis=2)
        j = np.argmin(dist, axis=1)
        if np.all(dist[np.arange(len(e)), j] < atol) and len(set(j)) == len(e):
            return j
        return None

    candidates = {
        "mirror y->-y (left/right)": np.diag([1.0, -1.0, 1.0]),
        "mirror x->-x (fore/aft)": np.diag([-1.0, 1.0, 1.0]),
    }
    group = {"identity": np.eye(3)}
    for name, o in candidates.items():
        if perm_of(o) is not None:
            group[name] = o
    # Close the set under products (at most four elements here).
    changed = True
    while changed:
        changed = False
        for n1, o1 in list(group.items()):
            for n2, o2 in list(group.items()):
                prod = o1 @ o2
                if not any(np.allclose(prod, o) for o in group.values()):
                    group[f"{n1} * {n2}"] = prod
                    changed = True
    return tuple(Symmetry(n, o, perm_of(o)) for n, o in group.items())
