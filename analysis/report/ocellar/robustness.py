"""Report sections for what the dissertation did not analyse: the output noise, mains
flicker and component tolerances of the 4-photodiode chain."""

import numpy as np

from bioflight.analysis.ocellar import plots
from bioflight.analysis.ocellar.conditions import DEFAULT
from bioflight.analysis.ocellar.robustness.tolerance import PERCENTILES, summarise
from bioflight.analysis.report.html import checks_table, esc, figure_html, rows_table
from bioflight.analysis.report.ocellar.chain import of
from bioflight.models.ocellar import bandpass as bp

__all__ = ["noise_section", "flicker_section", "tolerance_section"]


def noise_section(v, conditions=DEFAULT):
    nz = v.data["noise"]
    scale = nz["scale"]
    contrib = [(name, rms, rms / scale) for name, rms in nz["contributions"][:8]]
    return f"""<p>ngspice <code>.noise</code> of p_hat about vref on {esc(v.data['robustness_chain'].name)}, all
photodiodes at {conditions.e0:g} uW/cm<sup>2</sup> (an assumed scene, <code>analysis/ocellar/conditions.py</code>). The
TSL14S model carries the shot noise of its photocurrent and the thermal noise of its feedback resistor; the ISL28208
model its voltage and current noise (no 1/f noise: the datasheet page gives no corner). Integrated over the rate band
{conditions.rate_band[0]:g}-{conditions.rate_band[1]:g} rad/s: <b>{nz['rms'] * 1e6:.3g} uV rms</b>. With the rate
scale {scale * 1e3:.4g} mV per rad/s (measured; {nz['analytic_scale'] * 1e3:.4g} from the analytic scale, for the
assumed contrast k = {conditions.k_e:g} uW/cm<sup>2</sup> per rad) that is a <b>noise-equivalent rate of
{nz['equivalent_rate']:.3g} rad/s rms</b> ({np.degrees(nz['equivalent_rate']):.3g} deg/s). The scale, and with it this
figure, is proportional to the scene contrast k.</p>
{figure_html(plots.noise_plot(nz, nz["labels"]), "noise density",
             "The output noise density of p_hat and its largest contributors (identical curves drawn once): look at "
             "which source sets the total inside the rate band, since the band's integral is the rms figure and the "
             "noise-equivalent rate checked below.", checks=of(v.checks, "noise."))}
{rows_table(contrib, ["contributor", "V rms in the rate band", "as rad/s rms"])}
{checks_table(of(v.checks, "noise.", "scale.p_hat_per_rate"))}"""


def flicker_section(v, conditions=DEFAULT):
    fl, tol = v.data["flicker"], v.data["tolerance"]
    scale = v.data["noise"]["scale"]
    chain = v.data["robustness_chain"]
    stage = chain.stage("fwd")
    g10, g628 = abs(bp.response(stage, 10.0)), abs(bp.response(stage, 2 * np.pi * 100))
    rows = [(case, f, amps["p_hat"], amps["p_hat"] / scale, amps["q_hat"] / scale, amps.get("cm", np.nan))
            for (case, f), amps in fl["amplitudes"].items()]
    pct = summarise(tol, tol.get("scale"))
    mc_rows = [(k, *vals) for k, vals in pct.items() if k.startswith("flicker")]
    names = [f"{p}{'st' if p == 1 else 'th'} percentile" for p in PERCENTILES]
    in_phase = fl["amplitudes"][("in phase", 100.0)]["p_hat"] / scale
    med = np.median(tol["flicker"][100.0]["p_hat"]) / tol["scale"][0] if tol.get("scale") is not None else np.nan
    return f"""<p>A ripple of {100 * conditions.ripple_depth:g} % of e0 ({fl['ripple_uw']:.3g} uW/cm<sup>2</sup> peak) at 100 Hz
and 120 Hz (628 and 754 rad/s) on all four photodiodes. There the band-pass gain is {g628:.3g}, about
{20 * np.log10(g628 / g10):.0f} dB above its gain at 10 rad/s: the stage amplifies flicker more than the motion it is
meant to see. With the parts exactly at their values, in phase, the difference amplifiers reject it to
{in_phase:.2g} rad/s of false roll rate (the op-amps' own common-mode error and finite gain, and any difference between
the channels as drawn); with one lamp on another mains phase the rejection is gone and the ripple reads as rad/s of
rate. Every entry is compared with <code>flicker.expected</code>: each channel's own band-pass and the estimator's rows.</p>
{rows_table(rows, ["case", "Hz", "p_hat ripple (V)", "as roll rate (rad/s)", "as pitch rate (rad/s)", "cm (V)"])}
<p><b>With the BOM's tolerances the in-phase leak is set by the parts, not by the op-amps.</b> Over the
{tol['runs']} boards of the tolerance Monte Carlo the in-phase 100 Hz ripple reads as a median of {med:.3g} rad/s of
false roll rate, {med / in_phase if in_phase else float('nan'):.3g} times the matched-part figure above; the
percentiles, per axis and frequency:</p>
{rows_table(mc_rows, ["quantity"] + names)}
{checks_table(of(v.checks, "flicker."))}"""


def tolerance_section(v):
    tol = v.data["tolerance"]
    chain = v.data["robustness_chain"]
    nominal = bp.characteristic_frequencies(chain.stage("fwd"))
    pct = summarise(tol, tol.get("scale"))
    pct_rows = [(k, *vals) for k, vals in pct.items() if not k.startswith("flicker")]
    tol_text = ", ".join(f"{chain.part_name(k)} {100 * x:g} %" for k, x in tol["tolerances"].items())
    scale = tol["scale"][0] if tol.get("scale") is not None else None
    return f"""<p>{tol['runs']} runs in {tol['processes']} ngspice processes (seed {tol['seed']}), each part drawn as
nominal x (1 + N(0, tol/3)) clipped at +-tol, on {esc(tol['chain'])}, with the tolerance each part's BOM line states
(the Spec field of the schematic): {esc(tol_text)}. Each run fits wL, wH, wo to the forward channel, measures the matrix
E, the cross-axis leak (q_hat per unit roll relative to p_hat per unit roll) and the common-mode leak (p_hat for equal
light on all four, relative to p_hat for a unit roll) at 10 rad/s, and the in-phase flicker at 100 and 120 Hz (the
flicker section quotes its percentiles).</p>
{figure_html(plots.tolerance_histograms(tol, nominal, scale), "tolerance histograms",
             f"The spread over the {tol['runs']} Monte Carlo boards of the fitted corners, the matrix E and the "
             "leaks: each histogram should sit around the nominal board's value, and its tails are the percentiles "
             "the table quotes and the tolerance checks bound.", checks=of(v.checks, "tolerance."))}
{rows_table(pct_rows, ["quantity"] + [f"{p}{'st' if p == 1 else 'th'} percentile" for p in PERCENTILES])}
<p class=note>The cross-axis leak stays tiny because roll excites only the right/left channels and the pitch amplifier
sees only fwd/aft: a misaligned mounting of the photodiodes, not the electronics, would set it. The common-mode leak is
set by the mismatch of the band-pass channels (their capacitors' and resistors' tolerances), far more than by the
estimator's resistors.</p>
{checks_table(of(v.checks, "tolerance."))}"""
