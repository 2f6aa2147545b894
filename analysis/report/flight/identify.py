"""The report's section on the output-error identification of ch. 4.2.2: takes the computed
:class:`analysis.flight.identify.IdentifyStudy` and its checks."""

import numpy as np

from bioflight.analysis.flight import identify as ids
from bioflight.analysis.flight import identify_plots as plots
from bioflight.analysis.report.html import checks_table, esc, figure_html, fmt
from bioflight.models.flight import identify as idf
from bioflight.models.flight import lateral as lat
from bioflight.models.flight import roll

__all__ = ["identify_section"]


def _table(rn, printed=None):
    """Parameter, truth, mean estimate, sd over the runs, CRB at the truth, the output-error
    method's CRB (median), CRB as a share of the value, and the dissertation's CRB when given."""
    est = rn.estimates
    head = ("<tr><th class=l>parameter</th><th>truth</th><th>mean estimate</th><th>sd over runs</th>"
            "<th>CRB at truth</th><th>CRB, noise estimated (median)</th><th>CRB / |value|</th>"
            + ("<th>table 4.3 CRB</th><th>ours / table's</th><th class=l>unit (as printed)</th>" if printed else "")
            + "</tr>")
    rows = []
    for i, name in enumerate(rn.model.names):
        crb = rn.crb[i]
        cells = [fmt(rn.truth[i], 4), fmt(np.mean(est[:, i]), 4), fmt(np.std(est[:, i], ddof=1), 3), fmt(crb, 3),
                 fmt(np.median(rn.crb_est[:, i]), 3), f"{100 * crb / abs(rn.truth[i]):.2g} %"]
        if printed:
            value, bound, unit = printed[name]
            cells += [fmt(bound, 3), f"{crb / bound:.3g}", esc(unit)]
        rows.append(f"<tr><td class=l>{esc(name)}</td>" + "".join(
            f"<td class=l>{c}</td>" if printed and k == len(cells) - 1 else f"<td>{c}</td>"
            for k, c in enumerate(cells)) + "</tr>")
    return "<table>" + head + "".join(rows) + "</table>"


def identify_section(st, checks):
    r, la = st.roll, st.lateral
    amp_r, start_r, hw_r = idf.PHI_R_DOUBLET
    amp_d, start_d, hw_d = idf.D_I_DOUBLET
    sd = idf.NOISE_SD
    p0 = ids.unstable_pole(r.truth)
    poles = np.array([ids.unstable_pole(th) for th in r.estimates])
    sd_re, sd_im = ids.pole_sd(r.truth, r.crb_cov)
    ratio = la.crb / np.array([lat.TABLE_4_3[k][1] for k in la.model.names])
    rel = r.crb / np.abs(r.truth)
    w1, w2 = np.argsort(rel)[::-1][:2]
    return f"""<p>The identification flights of fig. 4.22, simulated (<code>models/flight/identify.py</code>): a
doublet of {amp_r:g} rad in the roll reference phi_r ({hw_r:g} s halves from t = {start_r:g} s) with d_i = 0, and a
doublet of {amp_d:g} counts in the actuator disturbance d_i ({hw_d:g} s halves) with phi_r = 0, each {idf.T_END:g} s
at {1 / idf.DT:g} Hz, flown through the closed loop with the law (4.56) (the open loop is unstable). The flights are
made by python-control (<code>forced_response</code> on the interconnected loops) from G_A (4.60) and table 4.3, and
white Gaussian noise is added: phi {np.degrees(sd['phi']):g} deg, p {np.degrees(sd['p']):g} deg/s, v {sd['v']:g} m/s
(assumed: the text gives no noise figures). Each of the N runs ({r.n} for G_A, {la.n} for the 2-DOF model; seeds
[{r.seed}, model, run]) re-identifies the parameters by output error: scipy's <code>least_squares</code> on
(measured - simulated) / sd from a start {100 * idf.PERTURB:g} % off each parameter at random, with central-difference
sensitivities; the simulator is the closed loop diagonalised, each mode filtered exactly (first-order hold). The
Cramer-Rao bound is (J^T J)^-1 of the weighted residuals' Jacobian at the truth; beside it, the output-error
method's version with the noise estimated from each run's residuals, at its estimate.</p>
<h3>G_A (4.60) from phi alone</h3>
<p>Eight free coefficients (numerator {", ".join(f"{v:g}" for v in roll.GA_NUM)}; denominator monic). Within the
model, T = K1 K3 S_i exactly ((4.57), (4.58)), so the d_i doublet brings nothing that a phi_r doublet of
d_i / (K1 K3) would not; the two flights differ only in shape. All eight are identifiable, but not equally: the
least certain, {esc(r.model.names[w1])} and {esc(r.model.names[w2])}, carry bounds of {100 * rel[w1]:.0f} % and
{100 * rel[w2]:.0f} % of their values.
Every run's G_A keeps the unstable complex pair: the truth's {p0.real:.3g} +- {p0.imag:.3g}j, the runs' mean
{np.mean(poles.real):.3g} +- {np.mean(poles.imag):.3g}j, sd {np.std(poles.real, ddof=1):.2g} and
{np.std(poles.imag, ddof=1):.2g} against the bound's {sd_re:.2g} and {sd_im:.2g} (delta method).</p>
{_table(r)}
{figure_html(plots.roll_fit(r), "figs. 4.23/4.24", "The first run: measured phi and the identified G_A's, for the "
             "reference doublet (fig. 4.24, T) and the actuator doublet (fig. 4.23, S_i), inputs dotted: the "
             "identified model's phi should run through the noisy measurement.")}
<h3>The 2-DOF lateral model (4.62) from v, p and phi</h3>
<p>Six free parameters, g and the kinematic row fixed, G tied to A. The table's bounds are much smaller than ours:
ours are {ratio.min():.2g} ({esc(la.model.names[int(np.argmin(ratio))])}) to {ratio.max():.0f}
({esc(la.model.names[int(np.argmax(ratio))])}) times the table's. A common change of the noise level or of the number
of flights would scale every bound by one factor; the text gives neither its noise nor its flights' length, so the
comparison is recorded, not explained away (<a href="#why-identification-crb">why</a>).</p>
{_table(la, lat.TABLE_4_3)}
{figure_html(plots.lateral_fit(la), "fig. 4.26", "The first run: v, p and phi measured and from the identified "
             "2-DOF model, for each doublet: the model's curves should run through the measurements.")}
{figure_html(plots.normalised_errors([r, la]), "normalised errors", "Every run's error in units of its Cramer-Rao "
             "bound: about 95 % should lie within the dashed +-2, and each parameter's sample sd should be near 1.",
             checks=[c for c in checks if c.name.endswith((".coverage", ".spread", ".mean"))])}
<p>The checks: the estimator's simulator against python-control's; the truth recovered from noiseless flights; every
run's minimum no higher than the truth's; for each parameter, the spread over the runs against the bound (ratio
within 1 +- {ids.STAT_Z:g} / sqrt(2 (N - 1))) and the mean within {ids.STAT_Z:g} CRB / sqrt(N); the share within
2 CRB against 95.45 %; the residuals' rms against the assumed noise; and the output-error bound against the
bound at the truth.</p>
{checks_table(checks)}"""
