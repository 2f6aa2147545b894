"""Independent expectations for the identification, sharing only the scene and the poses
with the Monte Carlo: the closed-form sky/ground gradient of (2.2), the relations a linear
sensor imposes on c and F, and the rate gains from static renders times the filter's
analytic factor, compared with the Monte Carlo's (:func:`compare_rate_gains`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import integrate

from bioflight.models.ocellar.identification.settings import FINAL_STATES, IdentificationResult, IdentificationSettings
from bioflight.models.ocellar.identification.signals import _rodrigues, filter_response, sample_poses
from bioflight.models.ocellar.identification.statistics import relative_variance
from bioflight.models.ocellar.ocellus import OcellarConfiguration, distinct_directions, measurement_matrix
from bioflight.models.scene import Scene, ray_bundle, render_luminances, rotation_matrix

__all__ = ["horizon_gradient", "linear_sensor_relations", "luminance_gradients", "RateGainExpectation",
           "expected_rate_gains", "expected_rate_gains_of", "RateGainCheck", "compare_rate_gains"]

# ------------------------------------------------------- independent expectations


def horizon_gradient(scene: Scene, fov_deg: float = 115.0, response_exponent: float = 1.0) -> float:
    """Analytic luminance gradient ``k`` (2.2) of a level ocellus at the horizon.

    The sky/ground model of (2.1)-(2.5) with the scene's radiances: a sky
    falling linearly in the sine of the elevation from ``sky_zenith`` to
    ``sky_horizon`` over a uniform ground of ``ground_radiance``, no
    buildings, no texture. For an ocellus of half-angle ``a`` whose weight per
    unit solid angle is ``cos(t)^n`` at the off-axis angle ``t``, pitching by
    ``alpha`` moves the horizon chord and tilts the sky, so at ``alpha = 0``

        k = [2 (L_h - L_g) int_0^a cos^(n+1) t dt
             + pi (L_z - L_h) int_0^a cos^(n+1) t sin t dt]
            / [2 pi L_z int_0^a cos^n t sin t dt].

    ``n = 1`` is the cosine response of :func:`bioflight.models.scene.ray_bundle`;
    ``n = -3`` is the pixel sum of a pinhole camera inside a circular mask
    (the dissertation's ocellus: uniform pixels are denser per solid angle by
    ``1 / cos^3`` off axis), for which a white sky over a black ground gives
    ``k = 2 / (pi tan a) = 0.406`` per rad at 115 deg.

    Parameters
    ----------
    scene : Scene
        Only the sky and ground radiances are used.
    fov_deg : float, optional
        Full field-of-view angle.
    response_exponent : float, optional
        ``n`` above.

    Returns
    -------
    float
        ``dI/d alpha`` (normalised luminance per radian of pitch or roll).
    """
    a = np.radians(fov_deg) / 2.0
    n = float(response_exponent)
    chord = integrate.quad(lambda t: np.cos(t) ** (n + 1.0), 0.0, a)[0]
    tilt = integrate.quad(lambda t: np.cos(t) ** (n + 1.0) * np.sin(t), 0.0, a)[0]
    norm = integrate.quad(lambda t: np.cos(t) ** n * np.sin(t), 0.0, a)[0]
    lz, lh, lg = scene.sky_zenith, scene.sky_horizon, scene.ground_radiance
    return float((2.0 * (lh - lg) * chord + np.pi * (lz - lh) * tilt) / (2.0 * np.pi * lz * norm))


def linear_sensor_relations(settings: IdentificationSettings) -> dict[str, float]:
    """What a linear, noise-free sensor behind the fixed filter must show.

    A sine of amplitude ``A`` in a rate state turns the ocellus by
    ``-A cos(omega t) / omega``; a sine in the matching angle turns it by
    ``A sin(omega t)``, ``j omega`` times as much per unit state. With ``H``
    the filter's response at ``omega`` and ``g`` the luminance gradient, the
    rate gain is ``g Im(H) / omega``, the angle gain ``euler_sign g Re(H)``,
    and the partial F-ratios (2.18) are ``2 (Im H / Re H)^2 / A^2`` and
    ``2 (Re H / Im H)^2 / A^2``. Harmonics and clutter only add to the fit
    error, so the F values are upper bounds, and at a common frequency
    ``F_rate * F_angle <= 4 / (A_rate A_angle)^2`` whatever the filter, the
    gain or the scene contrast.

    Parameters
    ----------
    settings : IdentificationSettings
        Its fixed filter (``hpf_cutoff_rad_s``, ``hpf_gain``) is used.

    Returns
    -------
    dict
        ``rate_factor`` (rate gain per unit gradient, ``Im H / omega`` at the
        rate frequency), ``angle_factor`` (angle gain per unit gradient, sign
        included, at the angle frequency), ``angle_to_rate`` (their ratio),
        ``F_velocity``, ``F_rate``, ``F_angle`` (upper bounds of the mean
        partial F-ratio) and ``F_product_bound``
        (``4 / (A_rate A_angle)^2``, meaningful when the two frequencies agree).
    """
    fs, wc, k = settings.sample_rate_hz, settings.hpf_cutoff_rad_s, settings.hpf_gain
    out = {}
    for kind, state in (("velocity", "u"), ("rate", "p"), ("angle", "phi")):
        amplitude, omega = settings.excitation(state)
        h = complex(filter_response(wc, fs, omega, k))
        if kind == "angle":
            out["angle_factor"] = settings.euler_sign * h.real
            out["F_angle"] = 2.0 * (h.real / h.imag) ** 2 / amplitude**2
        else:
            if kind == "rate":
                out["rate_factor"] = h.imag / omega
            out[f"F_{kind}"] = 2.0 * (h.imag / h.real) ** 2 / amplitude**2
    out["angle_to_rate"] = out["angle_factor"] / out["rate_factor"]
    out["F_product_bound"] = 4.0 / (settings.rate_amplitude * settings.angle_amplitude) ** 2
    return out


def luminance_gradients(
    scene: Scene,
    directions,
    positions,
    headings,
    swing_rad: float,
    n_nodes: int = 16,
    bundle=None,
) -> np.ndarray:
    """First-harmonic luminance gradient about the body x and y axes at level poses.

    The gradient of (2.1), ``g_x = dI/d(roll)`` and ``g_y = dI/d(pitch)``,
    measured the way a sine of swing ``a`` sees it: the first Fourier
    coefficient of ``I(a cos tau)`` per unit swing,

        g = (2 / (pi a)) int_0^pi I(a cos tau) cos tau d tau,

    by the midpoint rule in ``tau`` (Gauss-Chebyshev) on static renders
    rotated about each body axis. It tends to ``dI/d alpha`` as ``a -> 0``
    and is the exact fundamental gain of a sine of swing ``a``. No time
    simulation, no filter and no fit are involved.

    Parameters
    ----------
    scene : Scene
    directions : array_like, shape (n, 3)
        Ocellus directions (body axes).
    positions : array_like, shape (N, 3)
    headings : array_like, shape (N,)
    swing_rad : float
        Swing ``a`` of the rotation (rad).
    n_nodes : int, optional
        Quadrature nodes per axis.
    bundle : RayBundle, optional
        Rays (default :func:`bioflight.models.scene.ray_bundle`).

    Returns
    -------
    numpy.ndarray, shape (N, n, 2)
        ``[g_roll, g_pitch]`` per radian, ``I`` in [0, 1].
    """
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    head = np.atleast_1d(np.asarray(headings, dtype=float))
    dirs = np.atleast_2d(np.asarray(directions, dtype=float))
    tau = (np.arange(n_nodes) + 0.5) * np.pi / n_nodes
    angles = swing_rad * np.cos(tau)
    turns = np.concatenate([angles[:, None] * np.eye(3)[0], angles[:, None] * np.eye(3)[1]])
    steps = _rodrigues(turns)  # (2 n_nodes, 3, 3) body-axis rotations
    level = rotation_matrix(0.0, 0.0, head)  # (N, 3, 3)
    rots = np.einsum("nab,kbc->nkac", level, steps).reshape(-1, 3, 3)
    lum = render_luminances(scene, np.repeat(pos, 2 * n_nodes, axis=0), rots, dirs, bundle)
    lum = lum.reshape(pos.shape[0], 2, n_nodes, dirs.shape[0])
    g = 2.0 / (swing_rad * n_nodes) * np.einsum("nakd,k->nda", lum, np.cos(tau))
    return g


def _jackknife_relative_variance(c):
    """Relative variance (2.16) along axis 0, its jackknife standard error and
    the leave-one-out values (N, ...) the error comes from."""
    c = np.asarray(c, dtype=float)
    n = c.shape[0]
    rv = relative_variance(c, axis=0)
    if n < 3:
        return rv, np.full(rv.shape, np.inf), np.full(c.shape, np.nan)
    total, total2 = c.sum(axis=0), (c**2).sum(axis=0)
    mean_loo = (total[None] - c) / (n - 1)
    var_loo = np.clip((total2[None] - c**2) / (n - 1) - mean_loo**2, 0.0, None)
    with np.errstate(divide="ignore", invalid="ignore"):
        rv_loo = var_loo / mean_loo**2  # (1/N) sum (c/c_bar - 1)^2 = variance / c_bar^2
        se = _jackknife_se(rv_loo)
    return rv, np.where(np.isfinite(se), se, np.inf), rv_loo


def _jackknife_se(loo) -> np.ndarray:
    """Jackknife standard error from leave-one-out values along axis 0."""
    n = loo.shape[0]
    return np.sqrt((n - 1) / n * np.sum((loo - loo.mean(axis=0)) ** 2, axis=0))


@dataclass(frozen=True, eq=False)
class RateGainExpectation:
    """Independent expectation of the rate columns ``p, q`` of ``C``.

    Attributes
    ----------
    states : tuple of str
        ``("p", "q")``, the columns of the arrays below.
    gradient : numpy.ndarray, shape (N, n, 2)
        Static luminance gradients (:func:`luminance_gradients`), times
        ``settings.luminance_scale``.
    factor : float
        Gain from gradient to identified rate gain: ``Im H / omega`` of the
        fixed filter at the rate frequency, or 1 for a fitted filter (the
        fit's target is ``I' = dI/dt``).
    swing_rad : float
        Swing ``A / omega`` of the rate excitation the gradients were taken over.
    c : numpy.ndarray, shape (N, n, 2)
        Expected per-pose gains ``factor * gradient``.
    C_bar, C_bar_se : numpy.ndarray, shape (n, 2)
        Mean over poses (2.15) and its Monte Carlo standard error
        ``std / sqrt(N)``.
    R, R_se : numpy.ndarray, shape (n, 2)
        Relative variance (2.16) and its jackknife standard error.
    positions, headings : numpy.ndarray
        Poses used.
    """

    states: tuple[str, ...]
    gradient: np.ndarray
    factor: float
    swing_rad: float
    c: np.ndarray
    C_bar: np.ndarray
    C_bar_se: np.ndarray
    R: np.ndarray
    R_se: np.ndarray
    positions: np.ndarray
    headings: np.ndarray


def expected_rate_gains(
    scene: Scene,
    configuration: OcellarConfiguration,
    settings: IdentificationSettings,
    positions=None,
    headings=None,
    n_nodes: int = 16,
) -> RateGainExpectation:
    """Expected ``C_bar`` (2.15) and ``R`` (2.16)-(2.17) of the ``p, q`` columns.

    A second method, sharing only the scene and the poses with the Monte
    Carlo: the first-harmonic gradient of static renders at each pose
    (:func:`luminance_gradients`, swing ``A / omega`` of the rate sine)
    times the filter's analytic factor ``Im H / omega`` (or 1 for a fitted
    filter). The Monte Carlo instead integrates the motion in time, filters
    the sampled luminance from a steady state and fits (2.13) by least
    squares; agreement checks all of that.

    Parameters
    ----------
    scene : Scene
    configuration : OcellarConfiguration
    settings : IdentificationSettings
    positions, headings : array_like, optional
        Poses; default :func:`sample_poses` with ``settings`` (the Monte
        Carlo's poses; pass others for an unpaired comparison).
    n_nodes : int, optional
        Quadrature nodes of :func:`luminance_gradients`.

    Returns
    -------
    RateGainExpectation
    """
    return expected_rate_gains_of((configuration,), scene, settings, positions, headings, n_nodes)[configuration.name]


def expected_rate_gains_of(
    configurations,
    scene: Scene,
    settings: IdentificationSettings,
    positions=None,
    headings=None,
    n_nodes: int = 16,
) -> dict[str, RateGainExpectation]:
    """:func:`expected_rate_gains` of several configurations, shared ocelli rendered once.

    Returns
    -------
    dict
        ``configuration.name -> RateGainExpectation``.
    """
    if positions is None or headings is None:
        positions, headings = sample_poses(scene, settings)
    amplitude, omega = settings.excitation("p")
    swing = amplitude / omega
    bundle = ray_bundle(settings.n_rays, settings.fov_deg, settings.response_exponent)
    directions, rows = distinct_directions(configurations)
    grad_all = luminance_gradients(scene, directions, positions, headings, swing, n_nodes, bundle)
    grad_all = grad_all * settings.luminance_scale
    factor = 1.0 if settings.hpf_fit != "none" else linear_sensor_relations(settings)["rate_factor"]
    out = {}
    for cfg, idx in zip(configurations, rows):
        grad = grad_all[:, idx]
        c = factor * grad
        rv, rv_se, _ = _jackknife_relative_variance(c)
        se = c.std(axis=0, ddof=1) / np.sqrt(c.shape[0]) if c.shape[0] > 1 else np.full(c.shape[1:], np.inf)
        out[cfg.name] = RateGainExpectation(
            states=FINAL_STATES,
            gradient=grad,
            factor=float(factor),
            swing_rad=swing,
            c=c,
            C_bar=c.mean(axis=0),
            C_bar_se=se,
            R=rv,
            R_se=rv_se,
            positions=np.asarray(positions),
            headings=np.asarray(headings),
        )
    return out


@dataclass(frozen=True)
class RateGainCheck:
    """One pass/fail comparison of an identified rate entry with its expectation.

    Attributes
    ----------
    quantity : str
        "mean C (2.15)" or "relative variance (2.16)".
    output, state : str
        Row label and column (``p`` or ``q``).
    value, expected, tolerance : float
    passed : bool
        ``|value - expected| <= tolerance``.
    """

    quantity: str
    output: str
    state: str
    value: float
    expected: float
    tolerance: float
    passed: bool


def compare_rate_gains(
    result: IdentificationResult,
    expectation: RateGainExpectation,
    n_sigma: float = 3.0,
    rel_floor: float = 0.01,
    paired: bool | None = None,
) -> tuple[RateGainCheck, ...]:
    """Check the identified rate entries against the independent expectation.

    Only the entries the analytic (2.5) makes non-zero are checked (the
    cross entries have zero mean, where (2.16) is undefined). The tolerance
    is ``n_sigma`` Monte Carlo standard errors plus ``rel_floor * |expected|``:

    * unpaired (independent poses): the errors of the two estimates combined,
      ``std / sqrt(N)`` for the mean and the jackknife error for ``R``;
    * paired (the same poses, the default when they agree): the error of the
      pose-by-pose difference, ``std(c_mc - c_exp) / sqrt(N)``, and the
      jackknife error of ``R_mc - R_exp``. Sampling the poses then cancels
      and what is left is the difference of the two methods.

    The floor covers what no standard error does: the sampled filter's
    start-up (of order ``exp(-wc warmup)``) and the different discretisation
    of the swing by the two methods (50 time samples per period against the
    quadrature nodes), together under 1 % in a featureless world.

    Parameters
    ----------
    result : IdentificationResult
    expectation : RateGainExpectation
        For the same configuration and settings.
    n_sigma : float, optional
    rel_floor : float, optional
    paired : bool, optional
        Default: paired when the expectation's poses are the result's.

    Returns
    -------
    tuple of RateGainCheck
    """
    pattern = measurement_matrix(result.configuration)
    cols = [result.states.index(s) for s in expectation.states]
    c_mc = result.c[:, :, cols]
    c_ex = expectation.c
    if paired is None:
        paired = c_mc.shape == c_ex.shape and np.array_equal(result.positions, expectation.positions)
    rv_mc, rv_se_mc, loo_mc = _jackknife_relative_variance(c_mc)
    rv_ex, rv_se_ex, loo_ex = _jackknife_relative_variance(c_ex)
    n = c_mc.shape[0]
    if paired:
        diff = c_mc - c_ex
        se_c = diff.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.full(c_mc.shape[1:], np.inf)
        with np.errstate(invalid="ignore"):
            se_r = _jackknife_se(loo_mc - loo_ex) if n >= 3 else np.full(rv_mc.shape, np.inf)
        se_r = np.where(np.isfinite(se_r), se_r, np.inf)
    else:
        se_mc = c_mc.std(axis=0, ddof=1) / np.sqrt(n) if n > 1 else np.full(c_mc.shape[1:], np.inf)
        se_c = np.hypot(se_mc, expectation.C_bar_se)
        se_r = np.hypot(rv_se_mc, rv_se_ex)
    out = []
    for i, label in enumerate(result.configuration.labels):
        for j, state in enumerate(expectation.states):
            if abs(pattern[i, j]) < 1e-12:
                continue
            exp_c = float(expectation.C_bar[i, j])
            val = float(result.C_bar[i, cols[j]])
            tol = n_sigma * float(se_c[i, j]) + rel_floor * abs(exp_c)
            out.append(RateGainCheck("mean C (2.15)", label, state, val, exp_c, tol, abs(val - exp_c) <= tol))
            exp_r, val_r = float(rv_ex[i, j]), float(rv_mc[i, j])
            tol_r = n_sigma * float(se_r[i, j]) + rel_floor * abs(exp_r)
            out.append(
                RateGainCheck(
                    "relative variance (2.16)", label, state, val_r, exp_r, tol_r, abs(val_r - exp_r) <= tol_r
                )
            )
    return tuple(out)


