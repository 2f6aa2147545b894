"""HTML sections of the report for the analyses beyond the dissertation (noise,
flicker, tolerances) and for the Monte Carlo identification of chapter 2.1.2."""

import html

import numpy as np

from bioflight.models import bandpass as bp
from bioflight.models import estimator as est

from . import egomotion_plots, plots
from .checks import bound_check
from .conditions import DEFAULT
from .tolerance import PERCENTILES, summarise

__all__ = ["beyond_section", "board_section", "egomotion_checks", "egomotion_section"]


def _rows(items, head):
    out = "<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in head) + "</tr>"
    for row in items:
        out += "<tr>" + "".join(f"<td class=l>{html.escape(c)}</td>" if isinstance(c, str) else f"<td>{c:.4g}</td>"
                                for c in row) + "</tr>"
    return out + "</table>"


def beyond_section(v, figure_html, checks_table, conditions=DEFAULT):
    """Noise, flicker and tolerance results of the 4-photodiode chain."""
    nz, fl, tol = v.data["noise"], v.data["flicker"], v.data["tolerance"]
    scale = nz["scale"]
    of = lambda prefix: [c for c in v.checks if c.name.startswith(prefix)]
    stage = bp.BandPass.from_values(v.data["values"])
    g10, g628 = abs(bp.response(stage, 10.0)), abs(bp.response(stage, 2 * np.pi * 100))
    contrib = [(name, rms, rms / scale) for name, rms in nz["contributions"][:8]]
    flick = [(case, f, amps["p_hat"], amps["p_hat"] / scale, amps["q_hat"] / scale, amps.get("cm", np.nan))
             for (case, f), amps in fl["amplitudes"].items()]
    nominal = bp.characteristic_frequencies(stage)
    pct = summarise(tol)
    pct_rows = [(k, *vals) for k, vals in pct.items()]
    tol_text = ", ".join(f"{k} {100 * x:g} %" for k, x in sorted(tol["tolerances"].items()))
    return f"""<h2>7. Beyond the dissertation: noise</h2>
<p>ngspice <code>.noise</code> of p_hat about vref, all photodiodes at {conditions.e0:g} uW/cm<sup>2</sup>. The
TSL14S model carries the shot noise of its photocurrent and the thermal noise of its 5 MOhm; the ISL28208 model its
15.8 nV/rtHz and 80 fA/rtHz (no 1/f noise: the datasheet page gives no corner). Integrated over the rate band
{conditions.rate_band[0]:g}-{conditions.rate_band[1]:g} rad/s: <b>{nz['rms'] * 1e6:.2f} uV rms</b>. With the rate
scale {scale * 1e3:.2f} mV per rad/s (measured; {nz['analytic_scale'] * 1e3:.2f} from 2 RE k (R2/R1)/wo, for the
assumed contrast k = {conditions.k_e:g} uW/cm<sup>2</sup> per rad) that is a <b>noise-equivalent rate of
{nz['equivalent_rate']:.2e} rad/s rms</b> ({np.degrees(nz['equivalent_rate']):.3f} deg/s). The scale, and so
this figure, is proportional to the scene contrast k.</p>
{figure_html(plots.noise_plot(nz, nz["labels"]), "noise density")}
{_rows(contrib, ["contributor", "V rms in band", "rad/s rms"])}
{checks_table(of("noise.") + of("scale."))}
<h2>8. Beyond the dissertation: mains flicker</h2>
<p>A ripple of {100 * conditions.ripple_depth:g} % of e0 ({fl['ripple_uw']:.3g} uW/cm<sup>2</sup> peak) at 100 Hz
and 120 Hz (628 and 754 rad/s) on all four photodiodes. There the band-pass gain is {g628:.2f}, about
{20 * np.log10(g628 / g10):.0f} dB above its gain at 10 rad/s: the stage amplifies flicker more than the motion it
is meant to see. In phase, the difference amplifiers reject it (the residue is the op-amps' own common-mode error
and their finite gain working against the output resistance, <code>models.diffamp.common_mode_gain</code>); with one
lamp on another mains phase the rejection is gone and the ripple reads as several rad/s of rate.</p>
{_rows(flick, ["case", "Hz", "p_hat ripple (V)", "as roll rate (rad/s)", "as pitch rate (rad/s)", "cm (V)"])}
{checks_table(of("flicker."))}
<h2>9. Beyond the dissertation: component tolerances</h2>
<p>{tol['runs']} runs in one ngspice process (seed {tol['seed']}), each part drawn as nominal * (1 + N(0, tol/3))
clipped at +-tol, on {html.escape(tol['chain'])}, with the tolerances the board's BOM states for each role
(the Spec field of the schematic): {html.escape(tol_text)}. Each run fits wL, wH, wo to the
forward channel and measures the matrix E, the cross-axis leak (q_hat per unit roll relative to p_hat per unit roll)
and the common-mode leak (p_hat for equal light on all four, relative to p_hat for a unit roll) at 10 rad/s.</p>
{figure_html(plots.tolerance_histograms(tol, nominal), "tolerance histograms")}
{_rows(pct_rows, ["quantity"] + [f"{p}{'st' if p == 1 else 'th'} percentile" for p in PERCENTILES])}
<p class=note>The cross-axis leak is tiny because roll excites only the right/left channels and the pitch amplifier
sees only fwd/aft: a misaligned mounting of the photodiodes, not the electronics, would set it. The common-mode leak
is set by the mismatch of the band-pass channels (5 % capacitors), not by the 0.1 % estimator resistors.</p>
{checks_table(of("tolerance."))}"""


def board_section(v, summary, pictures, checks_table):
    """The KiCad board: what it is, its checks, and the pictures kicad-cli made of it."""
    b = v.data["board"]
    of = lambda prefix: [c for c in v.checks if c.name.startswith(prefix)]
    rules = summary.get("rules", {})
    rows = [("size", f"{summary.get('width_mm', float('nan')):.1f} x {summary.get('height_mm', float('nan')):.1f} mm"),
            ("copper layers", f"{summary.get('layer_count', '?')} ({', '.join(summary.get('copper_layers', []))}), "
                              f"{summary.get('thickness_mm', '?')} mm"),
            ("routing", f"{summary.get('track_segments', '?')} track segments, {summary.get('vias', '?')} vias, "
                        f"widths {summary.get('track_widths_mm', '?')} mm, {summary.get('zones', '?')} ground zones"),
            ("parts on the board", str(summary.get("parts_on_board", "?"))),
            ("rules", ", ".join(f"{k} {x}" for k, x in rules.items()) if isinstance(rules, dict) else str(rules)),
            ("KiCad", str(summary.get("kicad", "")))]
    table = "<table>" + "".join(f"<tr><th class=l>{html.escape(k)}</th><td class=l>{html.escape(x)}</td></tr>"
                                for k, x in rows) + "</table>"
    pics = "".join(f'<figure><img alt="{html.escape(alt)}" src="{html.escape(name)}" style="max-width:48%">'
                   f"<figcaption class=note>{html.escape(alt)}</figcaption></figure>" for name, alt in pictures)
    bp_checks = [c for ch in b["bandpass"] for c in of(f"board_bandpass_{ch}.")]
    return f"""<h2>10. The KiCad board (hardware/ocellar_pcb), simulated from its own schematic</h2>
<p>The netlist below is exported by <code>kicad-cli sch export netlist --format spice</code> from the schematic on
every run; the expected values are computed from the values read from the same schematic (each part's Role field),
so changing a part in KiCad changes both. The schematic PDF, Gerbers, BOM and positions are in
<code>build/ocellar_pcb/</code> (<code>bash scripts/board_outputs.sh</code>).</p>
{table}{pics}
{checks_table(of("board."))}
<h3>Band-pass channels on the board against (3.3), (3.4)</h3>{checks_table(bp_checks)}
<h3>Estimator and end-to-end matrices on the board</h3>{checks_table(of("board_estimator4."))}"""


def egomotion_checks(results):
    """The identified final C against the analytic pattern of (2.5)/C4 (a second method)."""
    out = []
    for key, res in results.items():
        unit = est.C4_UNIT if res.C_final.shape[0] == 4 else est.C3_UNIT
        k = np.mean(np.abs(res.C_final[np.abs(unit) > 0]))
        err = np.max(np.abs(res.C_final / k - unit))
        tag = "four" if res.C_final.shape[0] == 4 else "three"
        out.append(bound_check(f"egomotion.{tag}_C_pattern", "(2.5), (2.21)", err, 0.1, "of mean |c|",
                               stage="identification", note="final C scaled by its mean gain vs the analytic "
                               "pattern; tolerance: the 3-ocellus median gain may differ from the lateral ones"))
        missing = [s for s in ("p", "q") if s not in res.final_states]
        out.append(bound_check(f"egomotion.{tag}_p_q_encoded", "(2.16)-(2.20)", len(missing), 0, "states missing",
                               stage="identification", note="p and q pass both the R and the F test"))
    return out


def _markdown_table(text):
    lines = [ln.strip().strip("|").split("|") for ln in text.splitlines() if ln.strip()]
    head, body = lines[0], lines[2:]
    out = "<table><tr>" + "".join(f"<th>{html.escape(h.strip())}</th>" for h in head) + "</tr>"
    for row in body:
        out += "<tr>" + "".join(f"<td>{html.escape(c.strip())}</td>" for c in row) + "</tr>"
    return out + "</table>"


def egomotion_section(results, checks, figure_html, checks_table):
    """Figures and tables of the Monte Carlo identification, beside (2.15)-(2.23)."""
    parts = ["<h2>11. Monte Carlo identification of the ocellar measurement matrix (ch. 2.1.2)</h2>"]
    for key, res in results.items():
        s = res.settings
        kept = ", ".join(res.states_passing) or "none"
        rejected = ", ".join(res.states_rejected) or "none"
        parts.append(f"""<h3>{html.escape(res.configuration.name)}</h3>
<p>{s.n_positions} random positions and headings (seed {s.seed}); each of the eight states excited alone with a
unit sine; normalised luminance through a 115 deg field with a cosine angular response, high-passed by
wc s/(s + wc). States passing both tests (R &le; 1 and F &ge; 1) in our data: <b>{html.escape(kept)}</b>;
rejected: {html.escape(rejected)}. Final states: {html.escape(', '.join(res.final_states))}. Runtime
{res.runtime_s:.0f} s.</p>
{figure_html(egomotion_plots.plot_metric_comparison(res), "C_bar R P")}
{figure_html(egomotion_plots.plot_final_matrices(res), "final C and M")}
<details><summary>Per-element table</summary>{_markdown_table(egomotion_plots.metric_table(res))}</details>""")
        if res.C_final.shape[0] == 3:
            parts.append(figure_html(egomotion_plots.plot_gains_by_position(res), "gains by position (fig. 2.6)"))
    parts.append(checks_table(checks))
    return "\n".join(parts)
