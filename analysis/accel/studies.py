"""The accelerometer studies behind the report (compute only; ``checks`` judges, ``plots`` draws).

* :func:`crb_study` -- the estimator (2.50) on white noise against the Cramer-Rao bound;
* :func:`unequal_noise_study` -- the same array with the ADXL335's unequal noise (z twice x
  and y): plain least squares (2.50) against the bound, and the weighted estimator that meets it;
* :func:`noise_study`, :func:`position_study` -- figs. 2.10 and 2.11, with the first-order
  prediction of the position-error effect;
* :func:`calibration_study` -- the calibration of the project's simulated recordings, through
  the CSV files a lab would have, against their truth; and its dependence on the cutoff;
* :func:`subset_study` -- (3.17)/(3.18): sigma_e over random subsets of the calibrated axes.
"""

import math
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.signal import butter, sosfreqz

from bioflight.analysis.accel import simulated
from bioflight.analysis.accel.board_design import adxl335_axis_noise
from bioflight.analysis.accel.calibrate import Settings, run_calibration
from bioflight.analysis.accel.recording import read_recording
from bioflight.models.accel import simulation
from bioflight.models.accel.calibration.body_states import lowpass
from bioflight.models.accel.estimator import crb, estimator, estimators, full_rank, weighted_estimator
from bioflight.models.accel.geometry import quadrotor_chips
from bioflight.models.accel.kinematics import point_matrix

__all__ = ["crb_study", "unequal_noise_study", "UnequalNoiseStudy", "kantorovich_limit", "noise_study",
           "position_study", "position_predictions", "calibration_study", "CalibrationCase", "calibration_errors",
           "subset_study", "SubsetStudy", "CASES", "NS", "SNRS", "EPS"]

NS = np.arange(14, 37)
SNRS = np.array([2.0, 3.0, 4.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 50.0])
EPS = np.round(np.arange(0.0, 0.201, 0.02), 3)


def crb_study(samples=200_000, snr=10.0, seed=7):
    """sigma_e of every state for the 24-axis array on white noise, beside the bound."""
    rng = np.random.default_rng(seed)
    array = quadrotor_chips()
    x = simulation.multisine_motion(np.linspace(0, 100, samples), rng)
    case = simulation.run_case(array, x, snr, 0.0, rng)
    return {"sigma_e": case.sigma_e, "crb": case.crb_sd, "samples": samples, "snr": snr, "sigma": case.sigma,
            "relative_se": 1 / math.sqrt(2 * samples)}


@dataclass
class UnequalNoiseStudy:
    """Plain and weighted least squares on the 24-axis array with unequal white reading noise."""
    samples: int
    sigma: np.ndarray           # (n,) the noise the bound and the weighted estimator assume (m/s^2 rms)
    drawn: np.ndarray           # (n,) the noise drawn in the Monte Carlo
    crb_sd: np.ndarray          # (12,) sqrt diag (C^T S^-1 C)^-1
    ls_sandwich_sd: np.ndarray  # (12,) sqrt diag M S M^T, M = pinv(C) of (2.50)
    ls_mc_sd: np.ndarray        # (12,) sigma_e (2.54) of M on the drawn noise
    wls_mc_sd: np.ndarray       # (12,) sigma_e of the weighted estimator on the same draw
    kantorovich: float          # largest ratio of sds LS / bound that any C allows with these sigmas
    relative_se: float          # of one sigma_e from K samples: 1/sqrt(2 (K - 1))


def kantorovich_limit(sigma):
    """The largest sd of a linear combination of the least-squares estimate over its sd at the bound,
    for any C, with white noise of standard deviations ``sigma`` (the Kantorovich inequality,
    Bloomfield-Watson): (v_max + v_min) / (2 sqrt(v_max v_min)), v the variances."""
    v = np.asarray(sigma, dtype=float) ** 2
    return float((v.max() + v.min()) / (2 * math.sqrt(v.max() * v.min())))


def unequal_noise_study(samples=200_000, seed=8, drawn=None, assumed=None, f3db_hz=50.0):
    """The 24-axis array (unit gains, readings in m/s^2) with each axis' ADXL335 noise through a
    single pole at ``f3db_hz`` (z twice x and y, ``board_design.adxl335_axis_noise``).

    ``drawn`` replaces the noise the Monte Carlo draws, ``assumed`` the noise the weighted estimator
    is built for (both per axis); by default both are the array's own. The bound and least squares'
    own sandwich formula always use the array's own noise."""
    rng = np.random.default_rng(seed)
    array = quadrotor_chips(kappa=1.0)
    c = array.measurement_matrix()
    sigma = adxl335_axis_noise(array, f3db_hz)
    drawn = sigma if drawn is None else np.asarray(drawn, dtype=float)
    assumed = sigma if assumed is None else np.asarray(assumed, dtype=float)
    m = estimator(c, "24-axis array")
    m_w = weighted_estimator(c, assumed, "24-axis array")
    x = simulation.multisine_motion(np.linspace(0, 100, samples), rng)
    y = x @ c.T + drawn * rng.standard_normal((samples, array.n))
    return UnequalNoiseStudy(samples, sigma, drawn, np.sqrt(np.diag(crb(c, sigma))),
                             np.sqrt(np.diag((m * sigma ** 2) @ m.T)), simulation.standard_error(x, y @ m.T),
                             simulation.standard_error(x, y @ m_w.T), kantorovich_limit(sigma),
                             1 / math.sqrt(2 * (samples - 1)))


def noise_study(n_geometries=20, samples=2000):
    return simulation.noise_grid(NS, SNRS, n_geometries, samples)


def position_predictions(grid, n_geometries, samples, seed):
    """sigma_e of the position grid predicted by two routes that draw no reading noise, with
    the same geometries, motions and position errors as the grid:

    * first order: the bound in quadrature with M dC x, dC = C(r + Delta r) - C(r) (linear in
      Delta r, since H of (2.42) is affine in r) -- what makes sigma_e linear in eps_r;
    * decomposition: x - M~ (C x + nu) = M~ dC x - M~ nu exactly (M~ C~ = I), so sigma_e^2 =
      rms(M~ dC x)^2 + s^2 diag(M~ M~^T), evaluated without noise.

    Returns (first_order, decomposition), each (len(ns), len(eps), 12)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 10.0, samples)
    first = np.zeros((n_geometries, len(grid.ns), len(grid.values), 12))
    exact = np.zeros_like(first)
    for g in range(n_geometries):
        pool = simulation.random_geometry(max(grid.ns), rng)
        x = simulation.multisine_motion(t, rng)
        rng.standard_normal((len(grid.values), samples, max(grid.ns)))     # keep the stream in step with the grid
        gram_x = x.T @ x
        for i, n in enumerate(grid.ns):
            sub = pool.subset(np.arange(n))
            c = sub.measurement_matrix()
            m = estimator(c)
            sigma = float(np.sqrt(np.sum(c * (c @ gram_x)) / (samples * n)) / 50.0)     # rms of y = C x, / SNR
            bound = np.diag(crb(c, sigma))
            # every eps_r at once: dC (eps, n, 12), the model's estimators (eps, 12, n); the sum over
            # the samples of (x B^T)^2 for B = M dC is diag(B X B^T), X = x^T x
            c_moved = simulation.moved_matrices(sub, grid.values, seed, g, i)
            dc = c_moved - c
            m_moved = estimators(c_moved)
            b1, b2 = m @ dc, m_moved @ dc
            e1 = np.einsum("vsi,ij,vsj->vs", b1, gram_x, b1)
            e2 = np.einsum("vsi,ij,vsj->vs", b2, gram_x, b2)
            first[g, i] = np.sqrt(bound + e1 / (len(x) - 1))
            exact[g, i] = np.sqrt(sigma ** 2 * np.sum(m_moved ** 2, axis=2) + e2 / (len(x) - 1))
    return first.mean(0), exact.mean(0)


def position_study(n_geometries=20, samples=2000):
    grid = simulation.position_grid(NS, EPS, 50.0, n_geometries, samples)
    return (grid, *position_predictions(grid, n_geometries, samples, 2016))


# --------------------------------------------------------------------------- calibration
#: The recordings the calibration is judged on: the project's own, and three it was not tuned on.
CASES = {"own": simulated.Spec(seed=1),
         "seed": simulated.Spec(seed=2024),
         "geometry": simulated.Spec(seed=3, geometry="second"),
         "excitation": simulated.Spec(seed=4, excitation="slow-wide")}


def calibration_errors(array, truth):
    """Errors of a calibrated array against the truth: position rms (m), orientation (rad,
    the angle between the directions), gain (relative), bias (reading units), per axis."""
    dp = array.positions - truth.positions
    cosang = np.clip(np.sum(array.directions() * truth.directions(), axis=1), -1, 1)
    return {"position_rms_m": float(np.sqrt(np.mean(np.sum(dp * dp, axis=1)))),
            "position": np.linalg.norm(dp, axis=1), "orientation": np.arccos(cosang),
            "gain": array.kappa / truth.kappa - 1, "bias": array.bias - truth.bias}


@dataclass
class CalibrationCase:
    spec: simulated.Spec
    run: object                   # calibrate.CalibrationRun
    truth: object                 # SensorArray
    errors: dict
    linear_errors: dict
    z_scores: np.ndarray          # (n, 7) (estimate - truth) / sd (azimuth NaN for vertical axes)
    true_states: object           # BodyStates at run.t
    seconds: float
    cutoff_sweep: dict = field(default_factory=dict)


def _true_states_at(rec, run):
    """The recording's true body states at the calibration's samples, through the calibration's own
    low-passes (the poses' pre-smoothing at the recording's rate, thinning, then the cutoff at the kept
    rate; ``run.processing``), as its readings and states went: what a perfect estimate from those
    readings gives, so the subset study's error against it is the noise's and the calibration's, not
    the filter's attenuation of the motion."""
    p, s = run.processing, rec.states
    rate, fc, pre, step = p["rate_hz"], p["cutoff_hz"], p.get("pre_smoothing_hz"), p.get("thinning", 1)
    cols, t = (s.a, s.omega, s.alpha, s.g_body), rec.t
    if fc:
        def chain(v):
            if pre:
                return lowpass(lowpass(v, rate, pre)[::step], rate / step, fc)
            return lowpass(v, rate, fc)[::step]
        cols, t = tuple(chain(v) for v in cols), rec.t[::step]
    idx = np.rint((run.t - t[0]) * (len(t) - 1) / (t[-1] - t[0])).astype(int)
    return type(s)(*(v[idx] for v in cols))


def _recording(spec, folder):
    """(the simulated recording with its truth, the recording as read back from its CSV file)."""
    rec = simulated.make(spec)
    path, _ = simulated.write(Path(folder) / "recording.csv", rec, "mocap", spec)
    return rec, read_recording(path)


def _one(spec, folder, settings, recording=None):
    """One calibration of ``spec``'s recording (``recording``: from :func:`_recording`, made when None)."""
    rec, read = recording or _recording(spec, folder)
    started = time.perf_counter()
    run = run_calibration(read, settings)
    seconds = time.perf_counter() - started
    truth = rec.truth
    z = (run.calibration.array.parameters() - truth.parameters()) / run.calibration.sd
    z[:, 2] = np.angle(np.exp(1j * (run.calibration.array.azimuth - truth.azimuth))) / run.calibration.sd[:, 2]
    z[np.abs(np.cos(truth.elevation)) < 0.1, 2] = np.nan     # azimuth has no meaning for a vertical axis
    return CalibrationCase(spec, run, truth, calibration_errors(run.calibration.array, truth),
                           calibration_errors(run.calibration.linear, truth), z, _true_states_at(rec, run), seconds)


def calibration_study(cutoffs=(4.0, 6.0, 8.0, 10.0, 14.0)):
    """Every case of :data:`CASES` through CSV and back; the own case also at several cutoffs."""
    out = {}
    with tempfile.TemporaryDirectory(prefix="bioflight-accel-") as folder:
        own_recording = _recording(CASES["own"], folder)
        for name, spec in CASES.items():
            out[name] = _one(spec, folder, Settings(), own_recording if name == "own" else None)
        own = out["own"]
        for fc in cutoffs:                     # the same recording at each cutoff
            try:
                case = _one(CASES["own"], folder, replace(Settings(), cutoff_hz=fc), own_recording)
                own.cutoff_sweep[fc] = case.errors
            except Exception as exc:           # a cutoff that cannot calibrate is itself a result
                own.cutoff_sweep[fc] = str(exc)
    return out


# --------------------------------------------------------------------------- subsets
@dataclass
class SubsetStudy:
    ns: np.ndarray
    mean: np.ndarray            # mean sigma_e of pdot against the motion capture's pdot (as the text)
    sd: np.ndarray
    mean_truth: np.ndarray      # against the true pdot (simulation only)
    crb_mean: np.ndarray        # predicted from the filtered reading noise and each subset's calibrated C
    a: float
    c: float
    a_ci: float                 # 95 % half-widths
    c_ci: float
    chi2_dof: float
    subsets: int
    noise_lsb: float            # filtered reading noise sd used for the prediction
    reference_noise: float      # rms of the motion capture's pdot about the true pdot (rad/s^2)
    predicted: np.ndarray       # mean of sqrt(bound^2 + reference_noise^2): the prediction against the mocap pdot
    expected_fit: tuple         # (a, c, a 95 %, c 95 %) of the same fit to ``predicted``
    difference_ci: tuple        # 95 % half-widths of the fit to the paired differences mean - predicted


def _filtered_noise(case):
    """sd of the recording's white reading noise (plus quantisation) after the calibration's
    low-passes: the readings go through the same chain as the regressors -- forward and backward
    at the poses' pre-smoothing cutoff (``processing['pre_smoothing_hz']``, when there is one) at
    the recording's rate, thinned, then forward and backward at the cutoff at the kept rate."""
    noise_lsb = case.spec.noise_lsb
    p = case.run.processing
    rate, fc, pre, step = p["rate_hz"], p["cutoff_hz"], p.get("pre_smoothing_hz"), p.get("thinning", 1)
    if not fc:
        return math.sqrt(noise_lsb ** 2 + 1 / 12)
    # the second stage runs at the kept rate; the first removes everything near its Nyquist
    # frequency (pre = 2 fc, kept rate >= 20 fc), so the thinning aliases nothing of weight
    kept = rate / step if pre else rate
    f = np.linspace(0.0, kept / 2, 1 << 15)
    gain = np.abs(sosfreqz(butter(4, fc, fs=kept, output="sos"), worN=f, fs=kept)[1]) ** 4
    if pre:
        gain *= np.abs(sosfreqz(butter(4, pre, fs=rate, output="sos"), worN=f, fs=rate)[1]) ** 4
    power = np.trapezoid(gain, f) / (rate / 2)      # forward and backward: |H|^2 each, squared for power
    return math.sqrt((noise_lsb ** 2 + 1 / 12) * power)


def fit_3_18(ns, mean, se):
    """Weighted least squares of mean = a / (n - 11)^2 + c; returns a, c, 95 % half-widths, chi2/dof."""
    u = 1.0 / (ns - 11.0) ** 2
    design = np.column_stack([u, np.ones_like(u)]) / se[:, None]
    q, r = np.linalg.qr(design)
    coef = np.linalg.solve(r, q.T @ (mean / se))
    r_inv = np.linalg.inv(r)
    cov = r_inv @ r_inv.T
    resid = (mean - (coef[0] * u + coef[1])) / se
    dof = max(1, len(ns) - 2)
    chi2 = float(resid @ resid / dof)
    scale = max(1.0, chi2)                                 # widen the interval when the form does not fit
    half = 1.96 * np.sqrt(np.diag(cov) * scale)
    return float(coef[0]), float(coef[1]), float(half[0]), float(half[1]), chi2


def subset_study(case, subsets=500, ns=range(13, 25), seed=318):
    """(3.17)/(3.18) on a calibrated case: ``subsets`` random subsets for each n."""
    rng = np.random.default_rng(seed)
    run = case.run
    cal = run.calibration
    y = run.readings - cal.array.bias
    c_all = cal.array.measurement_matrix()
    ref, true = run.states.alpha[:, 0], case.true_states.alpha[:, 0]
    noise = _filtered_noise(case)
    ns = np.asarray(list(ns))
    ref_noise = float(np.sqrt(np.mean((ref - true) ** 2)))
    mean, sd, mean_true, pred, pred_ref, diff_sd = (np.zeros(len(ns)) for _ in range(6))
    k = len(y)
    for i, n in enumerate(ns):
        picks = np.array([np.sort(rng.choice(cal.array.n, n, replace=False)) for _ in range(subsets)])
        picks = picks[full_rank(c_all[picks])]          # a subset that cannot see every state is left out
        # every subset's pdot row of M = pinv(C) (2.50), spread over all axes (zero where not picked)
        rows = np.zeros((len(picks), cal.array.n))
        np.put_along_axis(rows, picks, np.linalg.pinv(c_all[picks])[:, 3, :], axis=1)
        pdot = y @ rows.T                                 # (K, subsets)
        err = np.sqrt(np.sum((ref[:, None] - pdot) ** 2, axis=0) / (k - 1))
        err_true = np.sqrt(np.sum((true[:, None] - pdot) ** 2, axis=0) / (k - 1))
        p = noise * np.sqrt(np.sum(rows ** 2, axis=1))
        pr = np.hypot(p, ref_noise)
        mean[i], sd[i], mean_true[i], pred[i] = np.mean(err), np.std(err, ddof=1), np.mean(err_true), np.mean(p)
        pred_ref[i] = np.mean(pr)
        diff_sd[i] = np.std(err - pr, ddof=1)
    # each mean's standard error: the spread over subsets, and the sampling error of one sigma_e
    # from K filtered samples (about K 2 fc / fs independent ones), which remains at n = 24 where
    # there is a single subset
    p = run.processing
    k_eff = k * min(1.0, 2 * run.settings.cutoff_hz * p["thinning"] / p["rate_hz"]) if run.settings.cutoff_hz else k
    sampling = mean / math.sqrt(2 * k_eff)
    se = np.sqrt(sd ** 2 / subsets + sampling ** 2)
    a, c, a_ci, c_ci, chi2 = fit_3_18(ns, mean, se)
    expected = fit_3_18(ns, pred_ref, se)[:4]
    diff = fit_3_18(ns, mean - pred_ref, np.sqrt(diff_sd ** 2 / subsets + sampling ** 2))
    return SubsetStudy(ns, mean, sd, mean_true, pred, a, c, a_ci, c_ci, chi2, subsets, noise, ref_noise, pred_ref,
                       expected, diff[2:4])


# --------------------------------------------------------------------------- claims of ch. 2.2.2
def axes_needed(sigma, ns, level):
    """For each column (an SNR) of sigma (len(ns), m): the n at which sigma falls to ``level``
    (log-linear interpolation; NaN where the grid does not reach it)."""
    out = np.full(sigma.shape[1], np.nan)
    for j in range(sigma.shape[1]):
        col = np.log(sigma[:, j])
        below = np.flatnonzero(col <= np.log(level))
        if len(below) == 0 or below[0] == 0:
            continue
        k = below[0]
        f = (np.log(level) - col[k - 1]) / (col[k] - col[k - 1])
        out[j] = ns[k - 1] + f * (ns[k] - ns[k - 1])
    return out


def contour_steepening(sigma, ns, snrs, level):
    """|dn/dSNR| along the contour sigma = level at its low-SNR end over that at its high-SNR end
    (> 1: more axes per unit of SNR lost as the SNR falls, the claim of ch. 2.2.2)."""
    n_req = axes_needed(sigma, ns, level)
    ok = np.flatnonzero(np.isfinite(n_req))
    if len(ok) < 3:
        return float("nan"), n_req
    lo, hi = ok[:2], ok[-2:]
    slope_lo = abs((n_req[lo[1]] - n_req[lo[0]]) / (snrs[lo[1]] - snrs[lo[0]]))
    slope_hi = abs((n_req[hi[1]] - n_req[hi[0]]) / (snrs[hi[1]] - snrs[hi[0]]))
    return float(slope_lo / slope_hi), n_req


def steepening_spread(grid, level, state=3, resamples=200, seed=210):
    """Relative sd of (simulated steepening / the bound's) when the geometries are resampled
    (bootstrap): how precisely the grid decides the contour claim."""
    rng = np.random.default_rng(seed)
    g = grid.per_geometry.shape[0]
    out = []
    for _ in range(resamples):
        pick = rng.integers(0, g, g)
        sim, _ = contour_steepening(grid.per_geometry[pick].mean(0)[..., state], grid.ns, grid.values, level)
        bound, _ = contour_steepening(grid.per_geometry_crb[pick].mean(0)[..., state], grid.ns, grid.values, level)
        if np.isfinite(sim) and np.isfinite(bound):
            out.append(sim / bound)
    return float(np.std(out, ddof=1)) if len(out) > 10 else float("inf")


def line_fit(x, y):
    """Slope, intercept and R^2 of a least-squares line."""
    slope, intercept = np.polyfit(x, y, 1)
    resid = y - (slope * x + intercept)
    return float(slope), float(intercept), float(1 - resid @ resid / np.sum((y - y.mean()) ** 2))


def fig_2_9_traces(seed=29, duration_s=4.0, samples=800):
    """The four panels of fig. 2.9: true pdot and its estimate for (a) n 14, SNR 50; (b) n 14,
    SNR 5; (c) n 36, SNR 5; (d) n 14, SNR 50 with ||Delta r||_inf = 0.1 ||r||_inf."""
    rng = np.random.default_rng(seed)
    pool = simulation.random_geometry(36, rng)
    t = np.linspace(0, duration_s, samples)
    x = simulation.multisine_motion(t, rng)
    panels = []
    for label, n, snr, eps in (("(a) n = 14, SNR 50", 14, 50.0, 0.0), ("(b) n = 14, SNR 5", 14, 5.0, 0.0),
                               ("(c) n = 36, SNR 5", 36, 5.0, 0.0), ("(d) n = 14, SNR 50, eps_r 0.1", 14, 50.0, 0.1)):
        sub = pool.subset(np.arange(n))
        c = sub.measurement_matrix()
        y = x @ c.T
        sigma = float(np.sqrt(np.mean(y * y)) / snr)
        moved = simulation.perturb_positions(sub.positions, eps, np.random.default_rng([seed, n]))
        model = np.einsum("ni,nij->nj", sub.gain_directions(), point_matrix(moved))
        x_hat = (y + sigma * rng.standard_normal(y.shape)) @ estimator(model).T
        panels.append((label, x_hat[:, 3], simulation.standard_error(x[:, 3:4], x_hat[:, 3:4])[0]))
    return t, x[:, 3], panels
