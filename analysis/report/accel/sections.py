"""The accelerometer part of the report: the model and its bound, the study of figs.
2.9-2.11, the calibration of simulated recordings, and the subset study (3.17)/(3.18).
Each takes the computed :class:`analysis.accel.verification.AccelResults`."""

import math

import numpy as np

from bioflight.analysis.accel import plots
from bioflight.analysis.accel.checks import LIMITS, error_measures
from bioflight.analysis.report.html import channel_table, checks_table, esc, figure_html, fmt, rows_table
from bioflight.models.accel.estimator import GeometryError, estimator, geometry_figures
from bioflight.models.accel.geometry import chip_array, quadrotor_chips
from bioflight.models.accel.inertia import MASS_KG
from bioflight.models.accel.kinematics import STATE_UNITS, STATES

__all__ = ["model_section", "study_section", "calibration_section", "subset_section"]


def _pick(checks, prefix):
    return [c for c in checks if c.name.startswith(prefix)]


def _flat_board_refusal():
    from bioflight.analysis.accel.board_design import ARRANGEMENTS
    flat = chip_array(ARRANGEMENTS["flat"])
    try:
        estimator(flat.measurement_matrix(), "four aligned chips on one flat stack board")
    except GeometryError as exc:
        return str(exc)
    return "(accepted: no refusal)"


def _network_html():
    from bioflight.analysis.accel import estimator_network as en
    d = en.network_design()
    p50, p99 = np.percentile(d.error_tol, [50, 99], axis=0)
    rows = []
    for k, r in enumerate(d.rows):
        kept = np.isfinite(r.e96.r_in)
        worst = float(np.max(np.abs(r.realised[kept] / r.weights[kept] - 1)))
        rows.append(f"<tr><td class=l>{esc(r.name)}</td><td>{fmt(en.FULL_SCALE[k], 3)}</td><td>{fmt(r.e96.rf, 3)}</td>"
                    f"<td>{int(kept.sum())}</td><td>{100 * worst:.2f} %</td><td>{100 * d.error_e96[k]:.3f} %</td>"
                    f"<td>{100 * p50[k]:.3f} %</td><td>{100 * p99[k]:.3f} %</td></tr>")
    return f"""<p>The rows of E M for the motor pods as mixed-sign summing amplifiers
(<code>models/accel/summing.py</code>, <code>analysis/accel/estimator_network.py</code>): full scale to
{en.OUTPUT_SWING:g} V about VREF, the largest weight of a row on {fmt(en.R_MIN)} ohm, inputs needing more than
{fmt(en.R_MAX)} ohm left out ({d.dropped} of {d.em.size}), then every resistor rounded to E96. Errors are rms over the
hand-held motion, as a fraction of full scale; the tolerance Monte Carlo draws every resistor uniformly within
{100 * en.TOLERANCE:g} % ({d.error_tol.shape[0]} boards).</p>
<table><tr><th class=l>output</th><th>full scale</th><th>Rf (E96)</th><th>inputs</th><th>worst weight, E96</th>
<th>error, E96</th><th>1 % parts, median</th><th>99th percentile</th></tr>{''.join(rows)}</table>"""


def _board_design_html():
    from bioflight.analysis.accel import board_design as bd
    xy, z = bd.axis_noise_adxl335()
    cands = bd.candidates()
    cols = ("ax", "az", "pdot", "qdot", "rdot", "p2", "pq")
    rows = "".join(f"<tr><td class=l>{esc(c.name)}</td><td>{c.array.n}</td><td>{c.rank}</td>"
                   + "".join(f"<td>{fmt(c.sd[s], 3)}</td>" for s in cols)
                   + f"<td class=l>{esc('; '.join(c.unseen) or '-')}</td></tr>" for c in cands)
    bias = bd.reduced_bias()
    return f"""<h3>Toward the analog estimator board: which arrangement</h3>
<p>The bound's standard deviation of each state for four arrangements (<code>analysis/accel/board_design.py</code>):
ADXL335s with 0.1 uF (50 Hz; {xy:.3g} m/s^2 rms on x and y, {z:.3g} on z, from the model), and the stand-in for the
dissertation's eight ADXL345s ({bd.ADXL345_NOISE:.3g} m/s^2 rms). Units: m/s^2 for a, rad/s^2 for the angular
accelerations, rad^2/s^2 for the rate products. A flat board cannot see every state; its reduced estimator keeps
nine and folds qr into pdot and -pr into qdot, an error of up to {bias['pdot']:.2g} rad/s^2 at
{bd.FLIGHT_RATES['q']:g} rad/s of pitch and {bd.FLIGHT_RATES['r']:g} rad/s of yaw (assumed rates).</p>
<table><tr><th class=l>arrangement</th><th>axes</th><th>rank</th>{''.join(f'<th>{c}</th>' for c in cols)}
<th class=l>cannot see</th></tr>{rows}</table>
{_network_html()}"""


def _unequal_html(u, checks):
    """Plain least squares against the bound where the noise is unequal (``studies.unequal_noise_study``)."""
    rows = rows_table([(s, u.crb_sd[k], u.ls_sandwich_sd[k], u.ls_sandwich_sd[k] / u.crb_sd[k], u.ls_mc_sd[k],
                        u.wls_mc_sd[k]) for k, s in enumerate(STATES)],
                      ["state", "CRB", "LS, sandwich", "LS / CRB", "LS, Monte Carlo", "weighted, Monte Carlo"], 5)
    excess = u.ls_sandwich_sd / u.crb_sd - 1
    return f"""<h3>Unequal noise: where least squares misses the bound</h3>
<p>The comparisons above are identities: with one noise level least squares has the covariance s^2 (C^T C)^-1 by
construction. The ADXL335 model's z axis is twice as noisy as its x and y (ENZ = 2 ENXY; here
{u.sigma.min():.3g} and {u.sigma.max():.3g} m/s^2 rms through 50 Hz). <b>That ratio is not verified</b>: the
datasheet's Table 1, which gives the z axis's noise density, is not among the stored pages; page 12 gives only the x
and y density (120 and 270 ug/rtHz at 3.6 and 2 V), and the sibling ADXL345's Figure 52 shows a ratio of 1.48, for
which the Kantorovich limit below would be smaller. With unequal noise, then, plain least squares M = pinv(C) is not
efficient: on the 24-axis array (unit gains, so the table is in the states' units) its sd is up to
<b>{100 * excess.max():.1f} %</b> above the bound (at {esc(STATES[int(np.argmax(excess))])}), within the Kantorovich
limit of {100 * (u.kantorovich - 1):.0f} % that no geometry can exceed with this noise ratio. The weighted estimator
(C^T S^-1 C)^-1 C^T S^-1 meets the bound. {u.samples} samples; one sd's relative standard error
{100 * u.relative_se:.2g} %.</p>
{rows}
<p>The daughterboard's rows realise plain least squares, E pinv(C), not the weighted estimator; on its geometry the
two are the same, since every chip's z axis lies along body z (the check <code>accel_board.efficiency</code>).</p>
<details><summary>The unequal-noise records</summary>{checks_table(_pick(checks, "accel.crb_unequal."))}</details>"""


def model_section(res):
    geo = geometry_figures(quadrotor_chips())
    gains = rows_table([(s, u, g) for s, u, g in zip(STATES, STATE_UNITS, geo.noise_gain)],
                       ["state", "unit", "noise gain per m/s^2 of reading noise"], 4)
    crb = res.crb
    crb_rows = rows_table([(s, crb["sigma_e"][k], crb["crb"][k], crb["sigma_e"][k] / crb["crb"][k])
                           for k, s in enumerate(STATES)], ["state", "sigma_e (2.54)", "CRB", "ratio"], 5)
    return f"""<p>The array model of <code>models/accel</code>: the acceleration of a point of the body (2.39) as H_i x
(2.42), a reading as kappa zeta^T (a_i - g_b) + b (2.43) -- with gravity, which the text leaves out --, C (2.47), the
estimate M y with M = pinv(C) (2.50) and force and torque E M y (2.51). E is built from the inertia tensor by
expanding omega x I omega, never transcribed; the mass is an assumption ({MASS_KG:g} kg, the text gives none) and only
scales the force rows. With gravity the array estimates the specific force a - g_b of the reference point, so
E M y gives the non-gravitational force m (a - g) -- thrust and aerodynamics --, which is what force feedback needs.</p>
<h3>The project's 24-axis array: what it sees</h3>
<p>Eight triaxial chips on a FlameWheel-330-sized frame (<code>models/accel/geometry.py</code>; the text does not list
its positions). Condition number of the direction-only C with the angular columns scaled by the rms radius
({1e3 * geo.radius_m:.0f} mm): <b>{geo.condition:.3g}</b>. States from worst to best seen: {esc(', '.join(geo.worst))}.
A flat board with aligned axes is refused, naming what it cannot see:</p>
<p><code>{esc(_flat_board_refusal())}</code></p>
<details><summary>Noise gain of every state</summary>{gains}</details>
<h3>The estimator against the Cramer-Rao bound</h3>
<p>White noise on every axis (SNR {crb['snr']:g}, {crb['samples']} samples; the Monte Carlo's own relative standard
error 1/sqrt(2K) = {100 * crb['relative_se']:.2g} %). For equal noise the least-squares M attains the bound
(C^T C)^-1 s^2; this project requires agreement within 2 %.</p>
{crb_rows}
{checks_table(_pick(res.checks, "accel.point_matrix") + _pick(res.checks, "accel.E_") + _pick(res.checks, "accel.io_")
              + _pick(res.checks, "accel.adxl345"))}
<details><summary>The twelve bound records</summary>{checks_table(_pick(res.checks, "accel.crb."))}</details>
{_unequal_html(res.unequal, res.checks) if res.unequal is not None else ""}
<h3>The ADXL335 model, for the analog estimator board</h3>
<p><code>spice/models/adxl335.lib</code>: a behavioural model of the analog, ratiometric part the daughterboard will
use (the ADXL345 of ch. 3.3 is digital). Each axis clamps at its full scale, has an internal pole, scales about
VS/2 by 0.1 VS per g, adds its noise and drives its pin through 32 kOhm, which with the user's capacitor sets the
bandwidth. Every figure is measured back from a simulation bench (<code>analysis/devices/adxl335.py</code>);
noise, poles, full scale and swing are assumptions, named in the library.</p>
{checks_table(res.adxl335)}
{_board_design_html()}
<p>The board these numbers led to, and its simulation from its own schematic, are in the section on the
daughterboard below.</p>"""


def study_section(res):
    g, p = res.noise, res.position
    claims = {c.name: c for c in res.checks if c.name.startswith(("accel.fig2_10", "accel.fig2_11"))}
    rows = []
    for name, text in (("accel.fig2_10.contours_steepen", "as SNR falls, axes must be added at an even greater rate"),
                       ("accel.fig2_11.linearity", "sigma_e grows linearly with eps_r"),
                       ("accel.fig2_11.more_axes", "more sensors reduce the effect of position error")):
        c = claims[name]
        rows.append(f"<tr><td class=l>{esc(text)}</td><td>{fmt(c.measured)}</td><td>{fmt(c.expected)}</td>"
                    f"<td class=l>{'holds' if c.agreement == 'agrees' else 'does not hold'}</td>"
                    f"<td class='l note'>{esc(c.note)}</td></tr>")
    ratio = g.ratio[..., 3]
    return f"""<p>As ch. 2.2.2 (<code>models/accel/simulation.py</code>): random arrays on a quadrotor-sized frame,
nested so that the n-axis array is the first n of 36; {g.n_geometries} geometries x {g.samples} samples per cell; one
noise level for the whole array, sigma = rms(y) / SNR; sigma_e (2.54) as printed. Shown for pdot, the state of
fig. 2.9 (rad/s^2); the records cover all twelve states.</p>
{figure_html(plots.fig_2_9(*res.fig_2_9), "fig. 2.9", "True and estimated roll angular acceleration in the four "
             "conditions of fig. 2.9 (one random geometry): the estimate should hug the truth with many axes and a "
             "high SNR and scatter more as axes are removed or the SNR falls, as in the text's panels.")}
{figure_html(plots.noise_contours(g), "fig. 2.10", "sigma_e of pdot over n and SNR (solid) should lie on the "
             "Cramer-Rao bound (dotted); right: their ratio at three SNRs, which should stay at 1 within the Monte "
             "Carlo's spread (every cell draws its own noise).",
             checks=_pick(res.checks, "accel.fig2_10."))}
<p>sigma_e / CRB over the whole grid (pdot): {ratio.min():.4f} to {ratio.max():.4f}.</p>
{figure_html(plots.position_error_lines(p, res.position_first_order, res.position_exact), "fig. 2.11",
             "sigma_e of pdot against the position error eps_r at SNR 50 for five array sizes (mean over the "
             "geometries): each line should rise linearly from the noise floor, on the first-order prediction, and "
             "lie lower for more axes; at n = 14 a few nearly singular arrays dominate the mean.",
             checks=_pick(res.checks, "accel.fig2_11."))}
<h3>The text's claims, decided by the data</h3>
<table><tr><th class=l>claim</th><th>simulated</th><th>predicted</th><th class=l>verdict</th><th class=l>how</th></tr>
{''.join(rows)}</table>
<p>Near eps_r = 0 sigma_e does not go to zero: the noise floor adds in quadrature, so the line does not pass through
the origin. At the smallest arrays (n = 14) the mean over geometries saturates at large eps_r (the perturbed inverse
changes with the error); the first-order prediction keeps rising there (docs/inconsistencies.md, "position-error").</p>
{checks_table(list(claims.values()))}"""


def _case_rows(res):
    rows = []
    for name, case in res.calibration.items():
        m = error_measures(case.errors)
        lin = case.linear_errors
        s = case.spec
        rows.append((name, f"{s.geometry}, {s.excitation}, seed {s.seed}", m["position_rms_mm"],
                     1e3 * lin["position_rms_m"], m["orientation_max_deg"], m["gain_max_pct"], m["bias_max_lsb"],
                     float(np.sqrt(np.nanmean(case.z_scores ** 2))), case.seconds))
    return rows_table(rows, ["case", "recording", "position rms (mm)", "linear phase only (mm)",
                             "orientation max (deg)", "gain max (%)", "bias max (LSB)", "rms z of the sds",
                             "time (s)"], 3)


def _sweep_rows(case):
    rows = []
    for fc, e in sorted(case.cutoff_sweep.items()):
        if isinstance(e, str):
            rows.append((f"{fc:g}", e, "", "", ""))
            continue
        m = error_measures(e)
        rows.append((f"{fc:g}", m["position_rms_mm"], m["orientation_max_deg"], m["gain_max_pct"],
                     m["bias_max_lsb"]))
    return rows_table(rows, ["cutoff (Hz)", "position rms (mm)", "orientation max (deg)", "gain max (%)",
                             "bias max (LSB)"], 3)


def calibration_section(res):
    own = res.calibration["own"]
    run = own.run
    p = run.processing
    limits = ", ".join(f"{k.replace('_', ' ')} {v:g}" for k, v in LIMITS.items())
    return f"""<p><code>bioflight accel calibrate RECORDING.csv --out DIR</code> on the project's simulated recordings
(<code>bioflight accel simulate</code>: eight ADXL345-like chips, gains scattered 2.5 %, biases 6 LSB, motion capture
noise 0.1 mm and 0.05 deg, 0.75 LSB rms reading noise, integer LSB, gravity included), written to CSV and read back
as a lab's file would be. Processing: {esc(p['states'])}; {p['edge_samples_dropped']} samples dropped at each end,
{p['samples_used']} used. Then the linear phase (3.8)-(3.16) with gravity (kappa = |mu_1..3|: no datasheet gain is
assumed) and the output-error refinement of all seven parameters of every axis. The calibration's accuracy limits: {esc(limits)}.
The "own" recording is the one the defaults were chosen on; the other three were not looked at before.</p>
{_case_rows(res)}
{figure_html(plots.positions_figure(run, own.truth), "fig. 3.17", "Calibrated positions and directions (arrows) "
             "against the truth (circles), own recording: each arrow should start on its circle and point the true "
             "way, within the calibration's accuracy limits.", checks=_pick(res.checks, "accel.calibration.own."))}
{figure_html(plots.output_figure(run), "fig. 3.18", "One axis' reading against the calibrated model, and the rms "
             "residual of every axis: the model should follow the reading, leaving residuals at the reading "
             "noise's level on every axis.")}
{figure_html(plots.rate_figure(run), "fig. 3.19", "Roll angular acceleration from the calibrated array (2.50) "
             "should lie on the motion capture's, apart from the motion capture's own differentiated noise.")}
<h3>Dependence on the smoothing cutoff (chosen from the readings' band: {run.settings.cutoff_hz:g} Hz here)</h3>
<p>The regressors (3.9) are formed from poses smoothed at twice the cutoff and only then low-passed like the readings,
so a low cutoff discards signal but bends no product of rates; a high one lets the twice-differentiated
motion-capture noise into the regressors (errors in the variables). Own recording:</p>
{_sweep_rows(own)}
<p>The standard deviations in calibration.json are the sandwich covariance of the output-error fit with Newey-West
weights (filtered residuals are coloured); the residuals carry the reading noise and the motion-capture noise in the
regressors, so "rms z" above should be near 1 (docs/accelerometers.md).</p>
{channel_table([(name, f"accel.calibration.{name}.") for name in res.calibration], res.checks)}"""


def subset_section(res):
    s = res.subsets
    pn = [math.comb(24, int(n)) for n in s.ns]
    rows = rows_table([(int(n), pn[i], s.mean[i], s.sd[i], s.mean_truth[i], s.crb_mean[i], s.predicted[i])
                       for i, n in enumerate(s.ns)],
                      ["n", "p_n (3.17)", "mean sigma_e vs mocap", "sd", "mean vs truth", "predicted vs truth",
                       "predicted vs mocap"], 4)
    return f"""<p>{s.subsets} random subsets of the calibrated axes of the own recording for each n from 13 to 24; the
estimate (2.50) of each subset's pdot against the motion capture's pdot (as the text does) and against the true
pdot through the calibration's own low-passes (as the readings went). The prediction is the bound for the filtered reading noise ({s.noise_lsb:.3f} LSB) and each subset's calibrated
C; against the motion capture it adds the reference's own noise, {s.reference_noise:.3g} rad/s^2 rms (attitude noise
differentiated twice).</p>
{figure_html(plots.subset_figure(s), "fig. 3.20", "sigma_e over random subsets of n axes: the means should "
             "fall with n along the fitted a/(n-11)^2 + c of (3.18) and lie near the bound's prediction.",
             checks=_pick(res.checks, "accel.subsets."))}
{rows}
<p>Fit of a/(n-11)^2 + c to the means against the motion capture: a = {s.a:.3g} +- {s.a_ci:.2g}, c = {s.c:.3g} +-
{s.c_ci:.2g} (95 %), chi^2 per degree of freedom {s.chi2_dof:.3g}; (3.18) prints a = 1, c = 0.014. The floor c is
the reference's noise, not the array's: it moves with the motion capture's noise and the cutoff. The text's
p_n for n = 13, "approximately 2.5 x 10^6", is {pn[0]:,}.</p>
{checks_table(_pick(res.checks, "accel.subsets."))}"""
