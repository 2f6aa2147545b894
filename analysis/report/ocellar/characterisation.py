"""The open-loop characterisation as a report section (dissertation ch. 3.2).

:func:`section_html` turns a ``CharacterisationResult`` into HTML: each figure beside
the dissertation figure it reproduces, the claim made there, whether the related
checks pass and -- a separate verdict -- whether the result agrees with the claim.
"""

from __future__ import annotations

import dataclasses
import html
import math

import numpy as np

from bioflight.analysis.ocellar.characterisation import plots as cplots
from bioflight.analysis.report.html import Markup, agreement_cell, checks_table, figure_html

__all__ = ["section_html"]


def _f(x, digits=3):
    return f"{x:.{digits}g}"


def _deg(x):
    return f"{x:+.1f}&deg;"


def _row(fig, claim, here, checks, agreement):
    return (f"<tr><td class=l>{fig}</td><td class=l>{claim}</td><td class=l>{here}</td>"
            f"<td class=l>{checks}</td><td class=l>{agreement}</td></tr>")


def _checks_named(result, *prefixes):
    return [c for c in result.checks if c.name.startswith(prefixes)]


def _passed(result, *prefixes):
    """'pass' / 'FAIL' for the checks behind a row of the claims table."""
    found = _checks_named(result, *prefixes)
    if not found:
        return "—"
    bad = [c.name for c in found if not c.passed]
    return '<span class="pass">pass</span>' if not bad else '<span class="fail">FAIL</span>: ' + ", ".join(bad)


def _agrees(result, name):
    """The agreement with the dissertation of one check record (agrees / differs / n/a)."""
    c = next((c for c in result.checks if c.name == name), None)
    return agreement_cell(c) if c is not None else "n/a"


def section_html(result):
    """HTML of the characterisation section."""
    r = result
    st, gy, model = r.settings, r.gyro, r.model
    wl, wh, wp = model.poles()
    s10 = next(x for x in r.sines if abs(x["omega"] - 10) < 1e-9)
    s100 = next(x for x in r.sines if abs(x["omega"] - 100) < 1e-9)
    lead = {round(x["omega"]): x for x in r.lead}
    ch = r.chirp
    cmin = st.coherence_min
    band_p = ch["bands"]["true_p"][cmin]
    band_90 = ch["bands"]["true_p"][0.9]
    cmp_t = ch["compare"]["true_p"]
    sf = r.surface
    amps = np.degrees(sf["amplitudes"])
    gain_db = sf["gain_gyro_db"]
    i3 = int(np.argmin(np.abs(amps - 3)))
    i45 = int(np.argmax(amps))
    j_low = int(np.argmin(np.abs(sf["omegas"] - 12.7)))
    flat = float(np.ptp(gain_db[i3, :j_low + 1]))
    within = np.flatnonzero(np.abs(gain_db[i3]) <= 1.0)
    j_1db = int(within[-1]) if within.size else 0
    pa_p, pa_q = r.preferred_axis["p_hat"], r.preferred_axis["q_hat"]
    sc = r.scale
    hd = r.headroom
    tm = r.timings
    all_ok = all(c.passed for c in r.checks)
    banner = (f'<div class="banner ok">All {len(r.checks)} characterisation checks pass.</div>' if all_ok else
              f'<div class="banner bad">{sum(not c.passed for c in r.checks)} of {len(r.checks)} checks FAIL.</div>')

    rows = "".join([
        _row("3.8", "gyro steady in amplitude at all w; ocelli match Vicon at medium and high w, "
                    "very low SNR at low w (50/100 Hz flicker)",
             f"p_hat follows the true rate from 0.6 rad/s up; at 100 rad/s gain {_f(s100['gain_true'])} "
             f"(gyro {_f(s100['gyro_gain'])}); no flicker is simulated. Above about wL = "
             f"{wl:.0f} rad/s the ocelli fall behind. The ragged low-w trace here comes from the renderer (see "
             "the figure), not from flicker",
             _passed(r, "sine", "circuit"), _agrees(r, "sine100.gain_vs_true")),
        _row("3.9", "coherence usable 4-50 rad/s; ocelli and gyro ~0 dB vs Vicon; growing phase delay "
                    "(Vicon timing offset)",
             f"coherence &ge; {cmin:g} from {_f(band_p[0])} to {_f(band_p[1])} rad/s (&ge; 0.9 up to "
             f"{_f(band_90[1])}); Welch within {100 * cmp_t['gain_err']:.2f} % and {cmp_t['phase_err']:.2f}&deg; "
             "of the circuit prediction; phase: circuit lag only",
             _passed(r, "chirp.true_p", "sine10."), _agrees(r, "sine10.gain_vs_true")),
        _row("3.10", "ocelli approach 0 dB vs gyro at high w, attenuated at low w; "
                     "ocelli ~50&deg; phase <i>lead</i> over the gyro at high w",
             f"0 dB at low w, {gain_db[i3, -1]:.1f} dB at 125 rad/s; phase vs gyro "
             f"{_deg(s100['phase_gyro'])} at 100 rad/s, a <b>lag</b> (predicted {_deg(s100['pred_phase_gyro'])})",
             _passed(r, "fig3_10.", "gyro."), _agrees(r, "fig3_10.ocelli_vs_gyro_phase_100rad_s")),
        _row("3.11 / 3.12", "gain and phase vs gyro roughly constant over w inside the motor envelope; "
                            "noise only at low w and low amplitude",
             f"gain within {flat:.2f} dB from 0.6 to {sf['omegas'][j_low]:.1f} rad/s at 3&deg;, phase independent "
             f"of amplitude; 45&deg; loses {gain_db[i3, 0] - gain_db[i45, 0]:.1f} dB (luminance map bends); "
             f"no clamping (TSL14S max {hd['tsl_max']:.2f} V)",
             _passed(r, "surface."), f"agrees up to {sf['omegas'][j_1db]:.0f} rad/s (within 1 dB and "
             f"{abs(sf['phase_gyro_deg'][i3, j_1db]):.0f}&deg;); above, " + _agrees(r, "sine100.gain_vs_true")),
        _row("3.14", "p_hat preferred axis 0.26&deg; (cosine fit)",
             f"p_hat {math.degrees(pa_p['PA']):.2f}&deg;, q_hat {math.degrees(pa_q['PA']):.2f}&deg; "
             f"(scene predicts {math.degrees(pa_p['PA_pred']):.2f}&deg; / {math.degrees(pa_q['PA_pred']):.2f}&deg;)",
             _passed(r, "pa."), _agrees(r, "pa.p_hat_vs_design")),
        _row("scale", "outputs scaled to rad/s (text of fig. 3.8)",
             f"{sc['measured'] * 1e3:.5g} mV per rad/s measured at {sc['amplitude_deg']:g}&deg; and "
             f"{sc['omega']:.3g} rad/s; expected {sc['expected'] * 1e3:.5g} = the analytic scale "
             f"{r.scale_v * 1e3:.5g} (k = {r.k_small:.4g} uW/cm<sup>2</sup>/rad, this scene) x the rate roll-off "
             f"{sc['rolloff']:.5f}; for the stated k_e = {sc['k_e']:g}: {sc['measured_at_k_e'] * 1e3:.4g} vs "
             f"{sc['analytic_k_e'] * 1e3:.4g} mV per rad/s", _passed(r, "scale."), "n/a"),
    ])

    figs = [
        ("Fig. 3.8 &mdash; chirp time history", cplots.chirp_time_history(r), "chirp time history",
         "p_hat, scaled to rad/s, should follow the true roll rate from about 1 rad/s up and fall behind above "
         "wL. Top: the whole chirp; below: windows at 1, 15 and 80 rad/s, like the dissertation's 10, 2 and 1 s "
         "segments. The ragged p_hat at low frequency is not flicker: the renderer's finite ray bundle makes the "
         "irradiance step slightly whenever a ray crosses an edge (horizon, wall, ground texture), the band-pass "
         "differentiates those steps, and at 1 rad/s the rate itself is only 0.1-0.2 rad/s. It plays the part the "
         "lamps' flicker plays in the dissertation: a disturbance fixed in size that swamps the small low-frequency "
         "rates.", ("sine", "circuit"), False),
        ("Fig. 3.9 &mdash; true rate to sensors", cplots.transfer_plot(r, "true"), "transfer true to sensors",
         "Where the coherence is high, the estimated gain and phase from the true rate to p_hat should lie on the "
         f"circuit model (dashed). Welch H1 (Hann, {st.welch_nperseg} samples = {st.welch_nperseg / st.fs:.1f} s, half overlap; the record "
         f"is lengthened to {r.chirp_motion.waveform.duration:.2f} s so that the segments tile it and its "
         "highest frequencies are used). Dashed: the circuit model with the scene's describing gain at the "
         "chirp's local amplitude, and the gyro model. The simulation has no motion-capture timing offset, so the "
         "dilating phase delay of fig. 3.9 is absent; what phase remains is the circuit's lag.", ("chirp.true_p", "sine10."), True),
        ("Fig. 3.10 &mdash; gyro to ocelli", cplots.transfer_plot(r, "gyro"), "transfer gyro to ocelli",
         "The phase of p_hat against the gyro should follow the circuit model's lag, below zero at high frequency; "
         "the dissertation's ~+50&deg; lead is marked, and the circuit cannot produce it (see below).",
         ("fig3_10.", "gyro."), True),
        ("Figs. 3.11 / 3.12 &mdash; amplitude-frequency surface", cplots.surface_plot(r), "surface",
         "Gain and phase of p_hat against the gyro should be flat over frequency and the same at every amplitude, "
         "each line on its prediction (dashed), except where the luminance map bends at large amplitude. "
         f"{sf['amplitudes'].size} amplitudes x {sf['omegas'].size} frequencies, one stepped-sine transient per "
         "amplitude; each point is a least-squares phasor over whole periods after a settling half period or more. "
         "The simulated motor is ideal: points the dissertation's stepper could not reach "
         f"({amps[i45]:g}&deg; at {sf['omegas'][-1]:g} rad/s asks for {sf['amplitudes'][i45] * sf['omegas'][-1]:.0f} "
         f"rad/s and {sf['amplitudes'][i45] * sf['omegas'][-1] ** 2:.0f} rad/s<sup>2</sup>) are included.",
         ("surface.",), True),
        ("Fig. 3.14 &mdash; preferred axis", cplots.preferred_axis_plot(r), "preferred axis",
         "Each output's signed response over the axis of rotation should be a cosine peaking on its design axis "
         f"(roll for p_hat, pitch for q_hat), tilted only by the scene's prediction. {st.pa_amplitude_deg:g}&deg; sine at {st.pa_omega:g} rad/s about horizontal axes every "
         f"{st.pa_azimuths_deg[1] - st.pa_azimuths_deg[0]:g}&deg;. The signed response is each phasor projected on "
         "the circuit's phase at that frequency, so a sign inversion would show up as a 180&deg; error. The "
         "residual tilt of the axes is the scene's: the estimator sees d(E_left - E_right)/d(pitch) = "
         f"{math.tan(pa_p['PA_pred']) * 100:.2f} % of the roll gradient here.", ("pa.",), False),
    ]
    fig_html = "".join(f"<h3>{title}</h3>" + figure_html(fig, alt, Markup(note), checks=_checks_named(r, *names),
                                                         bode=bode)
                       for title, fig, alt, note, names, bode in figs)

    l50, l100 = lead.get(50), lead.get(100)
    other = dataclasses.replace(gy, branch="underdamped" if gy.branch == "overdamped" else "overdamped")
    other_ph = math.degrees(np.angle(other.response(100.0)))
    other_rel = l100["circuit_vs_true"] - other_ph
    lead_html = f"""<h3>The phase lead of fig. 3.10: what the circuit predicts</h3>
<p>The circuit's rate response is p_hat/p = 2 k RE (R2/R1)/wo &middot; 1/((1 + s/wL)(1 + s/wH)(1 + s/wp)) with
wL = {wl:.1f}, wH = {wh:.1f} and wp = {wp:.0f} rad/s: three real poles and no zero, so against the true rate it can only
<b>lag</b>: {s10['pred_phase_true']:.1f}&deg; at 10 rad/s and {s100['pred_phase_true']:.1f}&deg; at 100 rad/s (SPICE:
{s10['phase_true']:.2f}&deg; and {s100['phase_true']:.2f}&deg;). The band-pass's zero at s = 0 only undoes the
integration from rate to angle; it adds no lead. The gyro model lags too ({l100['gyro_vs_true']:.1f}&deg; at
100 rad/s), but less, so the ocelli lag the gyro by {-l100['ocelli_vs_gyro']:.1f}&deg; at 100 rad/s and
{-l50['ocelli_vs_gyro']:.1f}&deg; at 50 rad/s. The dissertation reports the opposite sign, about +50&deg;.
Explanations that fit, none of which the text lets us confirm:</p>
<ul>
<li><b>Gyro latency.</b> If the gyro value paired with each ocelli sample were older than the model's
{1e3 * gy.total_delay:.1f} ms (filter 4.8 ms + half a 1 kHz sample), the ocelli would appear to lead. A +50&deg; lead
needs {1e3 * l100['extra_gyro_delay_s']:.1f} ms more at 100 rad/s and {1e3 * l50['extra_gyro_delay_s']:.1f} ms more at
50 rad/s: the order of one avionics loop period (12-20 ms, ch. 4), as if the gyro reading came from the previous
iteration. A fixed delay makes the lead grow with frequency, which "approximately 50&deg; at high frequencies"
does not exclude.</li>
<li><b>Phase convention.</b> Reading the cross-spectrum the other way round (conj(P<sub>xy</sub>)) flips the sign:
the predicted {l100['ocelli_vs_gyro']:.1f}&deg; would read {l100['conjugated']:+.1f}&deg;, a lead, but not 50&deg;.</li>
<li><b>The low-frequency attenuation</b> the dissertation sees in fig. 3.10 is not predicted either (the rate
response is flat down to DC). With a chirp of near-constant angle amplitude the low-frequency rate is small; noise on
the <i>input</i> of an H1 estimate (here the gyro) biases |H1| low by the factor 1/(1 + N/S) of that input's
noise-to-signal power ratio, which would look like attenuation exactly where the coherence is poor.</li>
</ul>
<p>The gyro filter's shape is a modelling choice (the datasheet gives only 42 Hz and 4.8 ms): the other second-order
filter that meets both numbers ({other.branch}, &zeta; = {other.zeta:.2f}) has {other_ph:.1f}&deg; at 100 rad/s
instead of {l100['gyro_vs_true']:.1f}&deg; and would make the ocelli lag the gyro by {-other_rel:.1f}&deg; instead of
{-l100['ocelli_vs_gyro']:.1f}&deg;. Neither shape turns the lag into a 50&deg; lead.</p>"""

    poles_text = "two real poles" if gy.zeta > 1 else "complex poles"
    runs_text = ", ".join(f"{html.escape(k)} {v['simulated_s']:.1f} s" for k, v in tm.get("runs", {}).items())
    setup = f"""<p><b>Rig.</b> {html.escape(r.viewpoint)}. Chain: {html.escape(r.chain)}. Gyro: MPU-6000 model,
second-order low-pass with the datasheet's DLPF_CFG = 3 figures (42 Hz at -3 dB, 4.8 ms group delay: &zeta; =
{gy.zeta:.3f}, &omega;n = {gy.wn:.1f} rad/s, {poles_text}), read {1e3 * gy.read_delay:.1f} ms late on average
(1 kHz register read asynchronously). Every motion turns the board about one fixed horizontal axis, so each
photodiode's irradiance is rendered once on a 0.05&deg; grid of that angle and interpolated at 1 kHz; an XSPICE
file source feeds the four light nodes. {tm['spice_runs']} transients, {tm['simulated_s']:.0f} s of motion
({runs_text});
run time {tm['total_s']:.0f} s ({tm['render_s']:.0f} s ray casting, ngspice {tm['spice_s']:.0f} s of CPU, two at a
time).</p>
<p><b>Expectations.</b> Every expected value is computed without SPICE: the band-pass (3.3), the TSL14S gain and
pole, the estimator (3.5) and the scene's describing gain g (the fundamental of the rendered irradiance per radian
at the stimulus amplitude). Scaling to rad/s: p_hat is divided by the analytic scale RE k (a2/wo_right - a1/wo_left)
= {r.scale_v * 1e3:.5g} mV per rad/s, with k = {r.k_small:.4g} uW/cm<sup>2</sup> per rad, this scene's roll contrast
at {st.scale_amplitude_deg:g}&deg;, the amplitude at which the scale is checked (the conditions' stated k_e is
{r.conditions.k_e:g}). The dissertation's numbers appear only in the 'dissertation' column and in the agreement
verdicts.</p>
<p><b>Tolerances.</b> SPICE against the linear circuit: {100 * r.tolerances.sine_gain:g} % and
{r.tolerances.sine_phase_deg:g}&deg; ({html.escape(r.tolerances.why['fidelity'])}). Welch estimates:
{100 * r.tolerances.welch_gain:g} % and {r.tolerances.welch_phase_deg:g}&deg; over bins with coherence &ge; {cmin:g}
({html.escape(r.tolerances.why['welch'])}). Preferred axes: {r.tolerances.pa_scene_deg:g}&deg; from the scene's
prediction and 1&deg; from the design axes.</p>"""

    return f"""{banner}
{setup}
<table><tr><th class=l>figure</th><th class=l>dissertation</th><th class=l>this simulation</th>
<th class=l>checks</th><th class=l>agreement with the text</th></tr>{rows}</table>
{fig_html}
{lead_html}
<h3>Checks</h3>
{checks_table(r.checks)}"""
