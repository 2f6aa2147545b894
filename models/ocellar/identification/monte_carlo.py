"""The Monte Carlo itself: render and fit every state at every pose, then the statistics,
thresholds and the final C and M (2.15)-(2.22); ``analyse`` records a failure instead of
raising when p or q is not resolved."""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from bioflight.models.ocellar.identification.settings import (
    FINAL_STATES,
    STATES,
    IdentificationResult,
    IdentificationSettings,
)
from bioflight.models.ocellar.identification.signals import (
    apply_high_pass,
    fit_high_pass,
    high_pass_filter,
    luminance_derivative,
    sample_poses,
    state_trajectory,
)
from bioflight.models.ocellar.identification.statistics import fit_gain, partial_f_ratio, relative_variance, symmetrise
from bioflight.models.ocellar.ocellus import (
    FOUR_OCELLI,
    THREE_OCELLI,
    OcellarConfiguration,
    distinct_directions,
    estimation_matrix,
)
from bioflight.models.scene import Scene, distinct_poses, make_scene, ray_bundle, render_luminances

__all__ = ["simulate_gains", "analyse", "run_identification", "identify"]

# ------------------------------------------------------------------------ simulation


def _simulation_filters(lum, settings: IdentificationSettings):
    """Gain and corner of the high-pass filter of each excitation at one pose.

    ``lum`` is the list of the eight luminance records (T_j, n). Returns two
    arrays of shape (8,).
    """
    n = len(STATES)
    if settings.hpf_fit == "none":
        wc = settings.hpf_cutoff_rad_s
        k = wc if settings.hpf_gain is None else settings.hpf_gain
        return np.full(n, float(k)), np.full(n, float(wc))
    fs = settings.sample_rate_hz
    windows = [settings.analysis_slice(s) for s in STATES]
    ders = [luminance_derivative(x[w], fs) for x, w in zip(lum, windows)]
    bounds = settings.fit_bounds()
    if settings.hpf_fit == "position":
        k, wc = fit_high_pass(lum, ders, windows, fs, bounds)
        return np.full(n, k), np.full(n, wc)
    fitted = [fit_high_pass([x], [d], [w], fs, bounds) for x, d, w in zip(lum, ders, windows)]
    return np.array([f[0] for f in fitted]), np.array([f[1] for f in fitted])


def _filters(gains, corners, settings: IdentificationSettings):
    """Discrete high-pass filter of each excitation, each distinct (corner, gain) built once."""
    built = {}
    out = []
    for k, wc in zip(gains, corners):
        # constant luminance (no fitted filter): any filter gives zero
        key = (float(wc), float(k)) if np.isfinite(wc) else (settings.hpf_cutoff_rad_s, settings.hpf_gain)
        if key not in built:
            built[key] = high_pass_filter(key[0], settings.sample_rate_hz, key[1])
        out.append(built[key])
    return out


def _position_gains(args):
    """Gains, fit errors and filters of every (output, state) pair at one pose.

    The eight excitations are rendered in one call, each distinct pose once: a sine
    returns to the same poses every period and passes most of them twice per period, so
    the 8 x 175 samples of the default settings hold about 200 distinct poses
    (:func:`bioflight.models.scene.distinct_poses`).
    """
    scene, directions, settings, position, heading = args
    bundle = ray_bundle(settings.n_rays, settings.fov_deg, settings.response_exponent)
    xs, poss, rots, wins = [], [], [], []
    for s in STATES:
        amplitude, omega = settings.excitation(s)
        x, pos, rot = state_trajectory(
            s, settings.time(s), omega, position, heading, amplitude, settings.euler_sign
        )
        xs.append(x)
        poss.append(pos)
        rots.append(rot)
        wins.append(settings.analysis_slice(s))
    poss, rots = np.concatenate(poss), np.concatenate(rots)
    first, repeat = distinct_poses(poss, rots)
    lum_all = render_luminances(scene, poss[first], rots[first], directions, bundle)[repeat]
    lum_all = lum_all * settings.luminance_scale
    lum = np.split(lum_all, np.cumsum([x.size for x in xs])[:-1])
    gains, corners = _simulation_filters(lum, settings)
    c = np.empty((lum_all.shape[1], len(STATES)))
    s2 = np.empty_like(c)
    for j, (x, w, (b, a)) in enumerate(zip(xs, wins, _filters(gains, corners, settings))):
        y = apply_high_pass(lum[j], b, a)
        c[:, j], s2[:, j] = fit_gain(x[w], y[w])
    return c, s2, gains, corners


def simulate_gains(
    scene: Scene,
    directions,
    settings: IdentificationSettings,
    positions,
    headings,
    progress: bool = False,
    return_filters: bool = False,
):
    """Run the single-state excitations at every pose and fit the gains.

    Parameters
    ----------
    scene : Scene
    directions : array_like, shape (n, 3)
        Ocellus directions (body axes) to render.
    settings : IdentificationSettings
    positions : array_like, shape (N, 3)
    headings : array_like, shape (N,)
    progress : bool, optional
        Print a line to stderr every 10 positions.
    return_filters : bool, optional
        Also return the high-pass gain and corner of every excitation.

    Returns
    -------
    c, s2 : numpy.ndarray, shape (N, n, 8)
    hpf_gain, hpf_corner : numpy.ndarray, shape (N, 8)
        Only with ``return_filters``.
    """
    dirs = np.atleast_2d(np.asarray(directions, dtype=float))
    jobs = [(scene, dirs, settings, p, h) for p, h in zip(np.asarray(positions), np.asarray(headings))]
    n = len(jobs)
    c = np.empty((n, dirs.shape[0], len(STATES)))
    s2 = np.empty_like(c)
    gains = np.empty((n, len(STATES)))
    corners = np.empty_like(gains)
    start = time.perf_counter()

    def report(k):
        if progress and ((k + 1) % 10 == 0 or k + 1 == n):
            print(
                f"identification: {k + 1}/{n} positions, {time.perf_counter() - start:.1f} s",
                file=sys.stderr,
                flush=True,
            )

    if settings.n_workers > 1 and n > 1:
        with ProcessPoolExecutor(max_workers=settings.n_workers) as pool:
            for k, out in enumerate(pool.map(_position_gains, jobs, chunksize=2)):
                c[k], s2[k], gains[k], corners[k] = out
                report(k)
    else:
        for k, job in enumerate(jobs):
            c[k], s2[k], gains[k], corners[k] = _position_gains(job)
            report(k)
    if return_filters:
        return c, s2, gains, corners
    return c, s2


def analyse(
    configuration: OcellarConfiguration,
    c,
    s2,
    settings: IdentificationSettings,
    positions,
    headings,
    runtime_s: float = float("nan"),
    hpf_gain=None,
    hpf_corner=None,
) -> IdentificationResult:
    """Statistics, thresholds and the final ``C`` and ``M`` from per-pose gains.

    Parameters
    ----------
    configuration : OcellarConfiguration
    c, s2 : array_like, shape (N, n, 8)
        Gains and fit errors in the configuration's row order.
    settings : IdentificationSettings
    positions, headings : array_like
        Poses the gains come from (stored in the result).
    runtime_s : float, optional
    hpf_gain, hpf_corner : array_like, shape (N, 8), optional
        Filters used (stored in the result).

    Returns
    -------
    IdentificationResult
        When ``p`` or ``q`` fails the tests the thresholded ``C`` is rank
        deficient: nothing is raised, ``M`` is all NaN and ``failure`` says
        which final states did not pass, so a pipeline can record a FAIL.
    """
    c = np.asarray(c, dtype=float)
    s2 = np.asarray(s2, dtype=float)
    C_bar = c.mean(axis=0)
    R = relative_variance(c, axis=0)
    F = partial_f_ratio(c, s2)
    P = F.mean(axis=0)
    kept = (R <= settings.r_threshold) & (P >= settings.f_threshold)
    passing = tuple(s for j, s in enumerate(STATES) if kept[:, j].any())
    C_sym, _ = symmetrise(C_bar, configuration, kept)
    cols = [STATES.index(s) for s in FINAL_STATES]
    C_final = C_sym[:, cols]
    failure = ""
    try:
        M = estimation_matrix(C_final, configuration)
    except ValueError as err:
        missing = [s for s in FINAL_STATES if s not in passing]
        failure = (
            f"final state(s) {', '.join(missing)} failed R <= {settings.r_threshold:g} and "
            f"P >= {settings.f_threshold:g}: {err}"
            if missing
            else str(err)
        )
        M = np.full((len(FINAL_STATES), C_final.shape[0]), np.nan)
    return IdentificationResult(
        configuration=configuration,
        settings=settings,
        states=STATES,
        c=c,
        s2=s2,
        F=F,
        C_bar=C_bar,
        R=R,
        P=P,
        kept=kept,
        states_passing=passing,
        final_states=FINAL_STATES,
        C_final=C_final,
        M=M,
        positions=np.asarray(positions),
        headings=np.asarray(headings),
        runtime_s=runtime_s,
        hpf_gain=None if hpf_gain is None else np.asarray(hpf_gain, dtype=float),
        hpf_corner=None if hpf_corner is None else np.asarray(hpf_corner, dtype=float),
        failure=failure,
    )


def run_identification(
    configurations=(THREE_OCELLI, FOUR_OCELLI),
    settings: IdentificationSettings | None = None,
    scene: Scene | None = None,
    progress: bool = False,
) -> dict[str, IdentificationResult]:
    """Identify ``C`` and ``M`` for several configurations from one set of renders.

    Ocelli shared between configurations (same direction) are rendered once.

    Parameters
    ----------
    configurations : sequence of OcellarConfiguration, optional
    settings : IdentificationSettings, optional
    scene : Scene, optional
        Default: ``make_scene(settings.scene_seed, settings.n_boxes)``.
    progress : bool, optional
        Print progress to stderr.

    Returns
    -------
    dict
        ``configuration.name -> IdentificationResult``.
    """
    settings = IdentificationSettings() if settings is None else settings
    scene = make_scene(settings.scene_seed, settings.n_boxes) if scene is None else scene
    unique, rows = distinct_directions(configurations)
    positions, headings = sample_poses(scene, settings)
    start = time.perf_counter()
    c, s2, gains, corners = simulate_gains(
        scene, unique, settings, positions, headings, progress, return_filters=True
    )
    runtime = time.perf_counter() - start
    return {
        cfg.name: analyse(
            cfg, c[:, idx], s2[:, idx], settings, positions, headings, runtime, gains, corners
        )
        for cfg, idx in zip(configurations, rows)
    }


def identify(
    configuration: OcellarConfiguration,
    settings: IdentificationSettings | None = None,
    scene: Scene | None = None,
    progress: bool = False,
) -> IdentificationResult:
    """Identify ``C`` and ``M`` for one configuration (see :func:`run_identification`)."""
    return run_identification((configuration,), settings, scene, progress)[configuration.name]


