"""Report sections of the ocellar chain: device models, the band-pass stage in every place
it is simulated (one table, a column per channel), the difference amplifier, the
estimation matrices and the dependence on the assumed op-amp figures. Every number in
the text is computed from the values of the run."""

import numpy as np

from bioflight.analysis.ocellar import plots
from bioflight.analysis.ocellar.bandpass_checks import ABOVE_POLES, BELOW_POLES, POINTS_PER_DECADE
from bioflight.analysis.ocellar.estimator_checks import M23_DISSERTATION
from bioflight.analysis.ocellar.values import CHANNELS4, matched, stage_of
from bioflight.analysis.report.html import channel_table, checks_table, figure_html, fmt, matrix_table
from bioflight.models.ocellar import bandpass as bp
from bioflight.models.ocellar import estimator as est

__all__ = ["devices_section", "bandpass_section", "diffamp_section", "estimator_section", "sensitivity_section",
           "of"]


def of(checks, *prefixes):
    return [c for c in checks if c.name.startswith(prefixes)]


def devices_section(v):
    return ("<p>Each figure of the TSL14S and ISL28208 models measured back from a simulation bench "
            "(<code>analysis/devices/</code>); the expected values are the model parameters or the datasheet "
            "figures they carry.</p>" + checks_table(of(v.checks, "tsl14s.", "isl28208.")))


def bandpass_section(v):
    d = v.data["bandpass"]
    f = d["analytic"]
    values = v.data["values"]
    top_db, top_deg = d["at_top"]
    loop_db, loop_deg = d["loop_at_top"]
    w_pk, pk = d["peak"]
    w_start, w_stop = d["w"][0], d["w"][-1]
    columns = [("stage bench (fwd values)", "bandpass."), ("4-diode chain, right", "chain4_bandpass.")]
    if "board" in v.data:
        columns += [(f"board, {ch}", f"board_bandpass_{ch}.") for ch in CHANNELS4]
    stages = {ch: stage_of(values, ch) for ch in CHANNELS4}
    corners = [(ch, *(bp.characteristic_frequencies(s)[k] for k in ("wL", "wH", "wo", "Amax")), *bp.true_peak(s))
               for ch, s in stages.items()]
    corner_rows = "".join(f"<tr><td class=l>{ch}</td>" + "".join(f"<td>{fmt(x, 5)}</td>" for x in row) + "</tr>"
                          for ch, *row in corners)
    order = ("below" if f["wL"] < f["wH"] else "above")
    match_text = ("All four channels have the same values." if matched(values) else
                  "<b>The channels differ</b> (see the board section for the leak this causes).")
    return f"""<p>The stage of (3.3) in three places: alone on a bench (<code>spice/stages/stages.lib</code> BANDPASS with
the buffered reference and the forward channel's values), inside the 4-photodiode chain of the stage netlists, and in
every channel of the netlist exported from the KiCad schematic. AC sweep {w_start:.3g} to {w_stop:.3g} rad/s at
{POINTS_PER_DECADE} points per decade (whole decades at least {BELOW_POLES:g} times below the lower pole and
{ABOVE_POLES:g} times above the upper one, so the sweep follows the values), compared with (3.3) evaluated from the same values; the characteristic
frequencies are fitted to the simulated response (Levy start, then nonlinear least squares) without knowledge of the
components. {match_text}</p>
<table><tr><th class=l>channel</th><th>wL (rad/s)</th><th>wH (rad/s)</th><th>wo (rad/s)</th><th>Amax = -Rf/Rs</th>
<th>peak at (rad/s)</th><th>true peak |H|</th></tr>{corner_rows}</table>
{figure_html(plots.bode_comparison(d, "Band-pass stage: SPICE against (3.3)"), "band-pass Bode",
             "The simulated magnitude and phase (top; stage bench, forward channel's values) should lie on (3.3) "
             "evaluated from the schematic's values over the whole sweep; the error (bottom) stays within the checks' "
             "bounds and grows towards the top of the sweep as the single-pole op-amp's loop gain predicts (dotted): "
             "that is where the assumed GBW starts to matter.", checks=of(v.checks, "bandpass."), bode=True)}
{channel_table(columns, of(v.checks, *(p for _, p in columns)))}
<p><b>Peak gain versus Amax.</b> (3.4) gives Amax = -Rf/Rs = {f['Amax']:.3g}, but with these values
wL = {f['wL']:.4g} rad/s lies {order} wH = {f['wH']:.4g} rad/s{": the two poles sit between the band edges and the "
"response never reaches |Amax|" if f['wL'] < f['wH'] else ""}. The denominator of (3.3) factors exactly as (1 + s/wL)(1 + s/wH),
so the true peak is at sqrt(wL wH) = {w_pk:.4g} rad/s with |H| = wL wH / (wo (wL + wH)) = {pk:.4g}
({20 * np.log10(pk):.3g} dB); Amax is the mid-band gain only when wH &lt;&lt; wL, and between two well-separated poles
in this order the gain is about Cs/Cf = {stages['fwd'].cs / stages['fwd'].cf:.3g}. Below wo the stage differentiates:
|H| = w/wo, phase -90 deg minus the pole lags.</p>
<p><b>Where the op-amp starts to matter.</b> At {w_stop:.3g} rad/s the simulated error is {top_db:+.4f} dB and
{top_deg:+.3f} deg. A single-pole op-amp of the model's GBW and AOL predicts {loop_db:+.4f} dB and {loop_deg:+.3f} deg
from the loop gain A/NG alone (dotted line); the small magnitude difference is the model's output resistance driving
Cf. The sensitivity section shows how the error scales with the assumed GBW.</p>"""


def diffamp_section(v):
    return ("<p>DC sweeps of V2, V1 and the common mode (both inputs together) around mid-rail, on the roll "
            "amplifier's values. CMRR = |Ad|/|Acm| with Ad = (a2 - a1)/2; with matched resistors the common-mode "
            "gain left is the op-amp's own (assumed) CMRR times the stage's noise gain and the attenuation "
            "R4/(R3+R4). Resistor tolerances are the subject of the tolerance Monte Carlo.</p>"
            + checks_table(of(v.checks, "diffamp.")))


def estimator_section(v):
    d4, d3 = v.data["estimator4"], v.data["estimator3"]
    cols4, cols3 = [f"bp_{c}" for c in est.ROWS4], [f"bp_{c}" for c in est.ROWS3]
    out2 = ["p_hat", "q_hat"]
    m21 = est.pseudo_inverse(np.array([[0, 8.34], [-8.33, 0], [8.33, 0]]), "C (2.21)")
    scale = d3["pitch_to_roll_scale"]
    tables4 = "".join(f"<div style='display:inline-block;margin-right:2em;vertical-align:top'><p class=note>{label}</p>"
                      f"{matrix_table(m, out2, cols4)}</div>" for label, m in (
                          ("measured E (SPICE, AC superposition)", d4["ac"]["E"].real),
                          (f"sigma (2k M4), sigma = -R2/R1 = {d4['sigma']:.4g}", d4["sigma"] * d4["unit"]),
                          ("measured DC, estimator alone", d4["dc"]["E"])))
    tables3 = "".join(f"<div style='display:inline-block;margin-right:2em;vertical-align:top'><p class=note>{label}</p>"
                      f"{matrix_table(m, rows, cols3)}</div>" for label, m, rows in (
                          ("measured E3 (SPICE)", d3["ac"]["E"].real, out2),
                          ("(3.5), (3.7) from the values", d3["circuit"], out2),
                          ("(2.23) as printed (rows [q, p])", M23_DISSERTATION, ["row 1 (q)", "row 2 (p)"]),
                          ("pinv of (2.21), rows [p, q]", m21, ["p", "q"])))
    t = d4["ac"]["T"]
    leaks = d4.get("leaks", {})
    return f"""<p><b>Conventions.</b> State order [p, q]; body axes x forward, y right, z down; rows [fwd, aft, right, left].
M4 = pinv(C4) = (1/2k) [[0,0,-1,1],[1,-1,0,0]]. The circuit acts on the band-pass outputs, which are <i>minus</i> the
filtered luminance (the stage inverts), so the matrix it realises from those nodes is E = sigma (2k M4) with
sigma = -R2/R1: p_hat - vref = bp_right - bp_left and q_hat - vref = bp_aft - bp_fwd for unit gains. E is measured by
superposition (unit AC irradiance on one photodiode at a time at {d4['ac']['omega']:g} rad/s, E = T B<sup>-1</sup>
with B the band-pass phasors) and independently by DC sweeps of each input of the estimator alone.</p>
{tables4}
<p>End-to-end matrix |T| from irradiance (V per uW/cm<sup>2</sup>) to (p_hat, q_hat) at {d4['ac']['omega']:g} rad/s
(phase of the right-to-p_hat entry: {np.degrees(np.angle(t[0, 2])):.3g} deg):</p>
{matrix_table(np.abs(t), out2, [f"E_{c}" for c in est.ROWS4])}
<p>Common-mode (spare amplifier) row, DC, from the band-pass nodes: {matrix_table([d4['dc']['cm_row']], ['cm'], cols4)}
Leaks at {d4['ac']['omega']:g} rad/s, as fractions of the wanted axis' gain: common mode into p_hat
{fmt(leaks.get('cm_into_p'), 3)}, into q_hat {fmt(leaks.get('cm_into_q'), 3)}; roll into q_hat
{fmt(leaks.get('roll_into_q'), 3)}, pitch into p_hat {fmt(leaks.get('pitch_into_p'), 3)}.</p>
{checks_table(of(v.checks, 'estimator4.'))}
<h3>The 3-photodiode circuit of fig. 3.1</h3>
{tables3}
<p><b>Inconsistencies named.</b> (2.22) defines x_hat = [p_hat, q_hat], but (2.23) prints the pitch row (median
ocellus only) first; pinv of (2.21) in [p, q] order is the row permutation shown on the right. (2.24) lists C's
rows in yet another order. The check below compares each measured row, scaled to its largest entry, with (2.23)
after the permutation. The scale differs too: pinv asks for a pitch gain {scale['pinv']:.3g} times the roll
gain (M = m [[2,0,0],[0,-1,1]] in (2.9)), while the circuit with the breadboard's Rc5 and Rc6 gives
{scale['circuit']:.3g}.</p>
{checks_table(of(v.checks, 'estimator3.'))}"""


def sensitivity_section(sens, assumed):
    """``sens``: [(name, rows, assumed value, unit)] with rows [(value, dB error, deg error)]."""
    if not sens:
        return ""
    figs = "".join(figure_html(plots.sensitivity_plot([(x, y) for x, _, y in rows], f"{name} of the ISL28208 model ({unit})",
                                                      "max |phase error| (deg)",
                                                      f"band-pass vs (3.3): dependence on {name}", mark),
                               f"sensitivity {name}",
                               f"The band-pass bench's largest phase error against (3.3) as the op-amp model's {name} "
                               f"is changed (the marker is the assumed {mark:g} {unit}): the error should stay under "
                               "the 0.5 deg bound at and around the assumed value, and show how far the assumption "
                               "could be wrong before the band-pass checks would fail.", bode=True)
                   for name, rows, mark, unit in sens)
    tables = "".join(
        f"<h3>{name}</h3><table><tr><th>{name} ({unit})</th><th>max |error| (dB)</th><th>max |error| (deg)</th></tr>"
        + "".join(f"<tr><td>{x:.3g}</td><td>{a:.4f}</td><td>{b:.3f}</td></tr>" for x, a, b in rows) + "</table>"
        for name, rows, _, unit in sens)
    gbw_rows = next((rows for name, rows, _, _ in sens if name == "GBW"), [])
    ok = [x for x, _, deg in gbw_rows if deg <= 0.5]
    holds = f"holds for every swept GBW from {min(ok):.3g} Hz up" if ok else "fails at every swept GBW"
    return f"""<p>The datasheet pages available give no GBW, slew rate or open-loop gain for the ISL28208
(<code>spice/models/isl28208.lib</code> states the assumed values: {assumed}). The band-pass bench is re-run with each
changed; the 0.5 deg phase bound {holds}. The TSL14S pole (FP, assumed) enters the end-to-end matrix as
1/(1 + j w/(2 pi FP)), far above the rate band.</p>{figs}{tables}"""
