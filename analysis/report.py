"""Writing the verification report: ``index.html`` with embedded figures, and
``checks.json`` with one record per check. Figures come from plots.py."""

import base64
import datetime as _dt
import html
import io
import json
from pathlib import Path

import numpy as np

from bioflight.models import estimator as est

from . import plots
from .bandpass_checks import POINTS_PER_DECADE, W_START, W_STOP
from .estimator_checks import M23_DISSERTATION
from .report_sections import beyond_section

__all__ = ["write_report", "figure_html", "checks_table"]

CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:auto;padding:1em;color:#222}
table{border-collapse:collapse;margin:.6em 0;font-size:13px}td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}.pass{color:#126b1e;font-weight:600}.fail{color:#b00020;font-weight:700}
.banner{padding:.6em 1em;border-radius:6px;margin:1em 0}.ok{background:#e5f5e8}.bad{background:#fde7ea}
img{max-width:100%}code{background:#f5f5f5;padding:0 3px}.note{color:#555;font-size:13px}"""


def figure_html(fig, alt):
    """A matplotlib figure as an embedded PNG (the report opens from disk)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    if plots.plt.fignum_exists(getattr(fig, "number", -1)):
        plots.plt.close(fig)
    data = base64.b64encode(buf.getvalue()).decode()
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def _fmt(x):
    if x is None:
        return "—"
    if isinstance(x, (int, float, np.floating)):
        return f"{x:.5g}"
    return html.escape(str(x))


def checks_table(checks):
    """The table 'dissertation | computed from components | measured | difference | pass/fail'."""
    rows = ["<table><tr><th class=l>check</th><th class=l>tests</th><th>dissertation</th>"
            "<th>computed from components</th><th>measured in SPICE</th><th>difference</th>"
            "<th>tolerance</th><th>unit</th><th>verdict</th><th class=l>note</th></tr>"]
    for c in checks:
        if c.kind == "bound":
            expected, diff, tol = "≤ " + _fmt(c.tolerance), "—", "bound"
        else:
            expected = _fmt(c.expected)
            diff = _fmt(c.difference) + (f" ({100 * c.difference / c.expected:+.3g} %)" if c.kind == "relative"
                                         and c.expected else "")
            tol = (f"{100 * c.tolerance:g} %" if c.kind == "relative" else f"± {c.tolerance:g}")
        verdict = '<span class="pass">pass</span>' if c.passed else '<span class="fail">FAIL</span>'
        rows.append(f"<tr><td class=l>{html.escape(c.name)}</td><td class=l>{html.escape(c.ref)}</td>"
                    f"<td>{_fmt(c.dissertation)}</td><td>{expected}</td><td>{_fmt(c.measured)}</td>"
                    f"<td>{diff}</td><td>{tol}</td><td>{html.escape(c.unit)}</td><td>{verdict}</td>"
                    f"<td class=l class=note>{html.escape(c.note)}</td></tr>")
    return "\n".join(rows) + "</table>"


def _matrix_table(m, rows, cols, fmt="{:.4g}"):
    head = "<tr><th></th>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols) + "</tr>"
    body = "".join("<tr><th>" + html.escape(r) + "</th>" + "".join(
        f"<td>{fmt.format(v)}</td>" for v in row) + "</tr>" for r, row in zip(rows, m))
    return f"<table>{head}{body}</table>"


def _of(checks, prefix):
    return [c for c in checks if c.name.startswith(prefix)]


def _bandpass_section(v):
    d = v.data["bandpass"]
    f = d["analytic"]
    top_db, top_deg = d["at_top"]
    loop_db, loop_deg = d["loop_at_top"]
    w_pk, pk = d["peak"]
    return f"""<h2>2. Band-pass stage (3.3), (3.4)</h2>
<p>Single channel (<code>spice/stages/stages.lib</code> BANDPASS with the buffered reference), AC sweep
{W_START:g} to {W_STOP:g} rad/s at {POINTS_PER_DECADE} points per decade, compared with (3.3) evaluated from the
same component values. The characteristic frequencies are fitted to the simulated response (Levy start, then
nonlinear least squares) without knowledge of the components.</p>
{figure_html(plots.bode_comparison(d, "Band-pass: SPICE vs (3.3)"), "band-pass Bode")}
{checks_table(_of(v.checks, "bandpass."))}
<p><b>Peak gain versus Amax.</b> (3.4) gives Amax = -Rf/Rs = {f['Amax']:.2f}, but with these values
wL = {f['wL']:.1f} rad/s lies <i>below</i> wH = {f['wH']:.1f} rad/s: the two poles sit at 106 and 909 rad/s and
the response never reaches |Amax|. The denominator of (3.3) factors exactly as (1 + s/wL)(1 + s/wH), so the true
peak is at sqrt(wL wH) = {w_pk:.1f} rad/s with |H| = wL wH / (wo (wL + wH)) = {pk:.3f} ({20 * np.log10(pk):.1f} dB);
between the poles the gain is about Cs/Cf = {v.data['values']['CS'] / v.data['values']['CF']:.2f}. Amax is the
mid-band gain only when wH &lt;&lt; wL. Below wo the stage differentiates: |H| = w/wo, phase -90 deg minus the pole lag.</p>
<p><b>Where the op-amp starts to matter.</b> At {W_STOP:g} rad/s the simulated error is {top_db:+.4f} dB and
{top_deg:+.3f} deg. A single-pole op-amp of the model's GBW and AOL predicts {loop_db:+.4f} dB and {loop_deg:+.3f} deg
from the loop gain A/NG alone (dotted line); the phase agrees, the small magnitude difference is the model's 60 ohm
output resistance driving Cf. Section 6 shows how the error scales with the assumed GBW.</p>"""


def _estimator_section(v):
    d4, d3 = v.data["estimator4"], v.data["estimator3"]
    cols4, cols3 = [f"bp_{c}" for c in est.ROWS4], [f"bp_{c}" for c in est.ROWS3]
    light4 = [f"E_{c}" for c in est.ROWS4]
    t_mag = np.abs(d4["ac"]["T"])
    panels4 = [("measured E (SPICE, AC superposition)", d4["ac"]["E"].real, ["p_hat", "q_hat"], cols4),
               (f"sigma (2k M4), sigma = {d4['sigma']:g}", d4["sigma"] * d4["unit"], ["p_hat", "q_hat"], cols4),
               ("measured DC, estimator alone", d4["dc"]["E"], ["p_hat", "q_hat"], cols4)]
    m21 = est.pseudo_inverse(np.array([[0, 8.34], [-8.33, 0], [8.33, 0]]), "C (2.21)")
    panels3 = [("measured E3 (SPICE)", d3["ac"]["E"].real, ["p_hat", "q_hat"], cols3),
               ("(3.5), (3.7) from components", d3["circuit"], ["p_hat", "q_hat"], cols3),
               ("(2.23) as printed (rows [q, p])", M23_DISSERTATION, ["row 1 (q)", "row 2 (p)"], cols3),
               ("pinv of (2.21), rows [p, q]", m21, ["p", "q"], cols3)]
    scale = d3["pitch_to_roll_scale"]
    return f"""<h2>4. Estimation matrices (2.22)-(2.25)</h2>
<p><b>Conventions.</b> State order [p, q]; body axes x forward, y right, z down; rows [fwd, aft, right, left].
M4 = pinv(C4) = (1/2k) [[0,0,-1,1],[1,-1,0,0]]. The circuit acts on the band-pass outputs, which are
<i>minus</i> the filtered luminance (the stage inverts), so the matrix it realises from those nodes is
E = sigma (2k M4) with sigma = -R2/R1 = {d4['sigma']:g}: p_hat - vref = bp_right - bp_left and
q_hat - vref = bp_aft - bp_fwd, in volts per volt. E is measured by superposition: unit AC irradiance on one
photodiode at a time at {d4['ac']['omega']:g} rad/s, E = T B<sup>-1</sup> with B the band-pass phasors; and
independently by DC sweeps of each input of the estimator alone.</p>
{figure_html(plots.matrix_comparison(panels4, "4-photodiode board"), "M4 comparison")}
<p>End-to-end matrix |T| from irradiance (V per uW/cm<sup>2</sup>) to (p_hat, q_hat) at {d4['ac']['omega']:g} rad/s
(phase: {np.degrees(np.angle(d4['ac']['T'][0, 2])):.1f} deg on the right-to-p_hat entry):</p>
{_matrix_table(t_mag, ['p_hat', 'q_hat'], light4, '{:.4e}')}
<p>Common-mode (spare amplifier) row, DC, from the band-pass nodes: {_matrix_table([d4['dc']['cm_row']], ['cm'], cols4)}</p>
{checks_table(_of(v.checks, 'estimator4.'))}
<h3>The 3-photodiode circuit of fig. 3.1</h3>
{figure_html(plots.matrix_comparison(panels3, "3-photodiode circuit vs (2.23)"), "M3 comparison")}
<p><b>Inconsistencies named.</b> (2.22) defines x_hat = [p_hat, q_hat], but (2.23) prints the pitch row (median
ocellus only) first; pinv of (2.21) in [p, q] order is the row permutation shown on the right. (2.24) lists C's
rows in yet another order. The check below compares each measured row, scaled to its largest entry, with (2.23)
after the permutation. The scale differs too: pinv asks for a pitch gain {scale['pinv']:.0f} times the roll
gain (M = m [[2,0,0],[0,-1,1]] in (2.9)), while the circuit with Rc5 = Rc6 gives {scale['circuit']:.2g}: to match
(2.9), R5/R4 of (3.7) would have to be 2.</p>
{checks_table(_of(v.checks, 'estimator3.'))}"""


def _sensitivity_section(sens):
    if not sens:
        return ""
    figs = "".join(figure_html(plots.sensitivity_plot([(x, y) for x, _, y in rows], f"{name} of the ISL28208 model",
                                                      "max |phase error| (deg)",
                                                      f"band-pass vs (3.3): dependence on {name}", mark),
                               f"sensitivity {name}") for name, rows, mark in sens)
    tables = "".join(
        f"<h3>{html.escape(name)}</h3><table><tr><th>{html.escape(name)}</th><th>max |dB error|</th>"
        f"<th>max |deg error|</th></tr>" + "".join(
            f"<tr><td>{x:.3g}</td><td>{a:.4f}</td><td>{b:.3f}</td></tr>" for x, a, b in rows) + "</table>"
        for name, rows, _ in sens)
    return f"""<h2>6. Dependence on the assumed op-amp figures</h2>
<p>The datasheet pages available give no GBW, slew rate or open-loop gain for the ISL28208
(<code>spice/models/isl28208.lib</code> states the assumed values). The band-pass bench is re-run with each
changed; the 0.5 deg phase bound of section 2 holds down to a GBW of about 0.2 MHz. The TSL14S pole (FP, assumed
1.35 kHz) enters the end-to-end matrix as 1/(1 + j w/(2 pi FP)): at 10 rad/s even FP = 100 Hz changes it by
0.03 % in magnitude and 0.9 deg in phase, so the results do not depend on it in the rate band.</p>{figs}{tables}"""


def write_report(v, out_dir, versions, sensitivity=(), extra_sections=()):
    """Write index.html and checks.json into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    failed = [c for c in v.checks if not c.passed]
    record = {"generated": stamp, "versions": versions, "passed": not failed,
              "counts": {"total": len(v.checks), "failed": len(failed)},
              "checks": [c.as_record() for c in v.checks]}
    (out / "checks.json").write_text(json.dumps(record, indent=1, default=float) + "\n")
    vers = "".join(f"<tr><td class=l>{html.escape(k)}</td><td class=l>{html.escape(str(x))}</td></tr>"
                   for k, x in versions.items())
    banner = (f'<div class="banner ok">All {len(v.checks)} checks pass.</div>' if not failed else
              f'<div class="banner bad">{len(failed)} of {len(v.checks)} checks FAIL: '
              + ", ".join(html.escape(c.name) for c in failed) + "</div>")
    values = v.data["values"]
    value_rows = "".join(f"<tr><td class=l>{k}</td><td>{x:.4g}</td></tr>" for k, x in values.items())
    body = f"""<!doctype html><html><head><meta charset="utf-8"><title>Ocellar sensor verification</title>
<style>{CSS}</style></head><body>
<h1>Ocellar rate sensor: SPICE against the dissertation's equations</h1>
<p class=note>Generated {stamp}. Every expected value is computed from the component values the netlists use;
the dissertation's numbers are shown beside them for comparison only.</p>
{banner}
<table><tr><th class=l>tool</th><th class=l>version</th></tr>{vers}</table>
<details><summary>Component values (from the KiCad schematic, via build/values.inc)</summary><table>{value_rows}</table></details>
<h2>1. Device models</h2>
<p>Each figure of the TSL14S and ISL28208 models measured back from a simulation bench
(<code>analysis/device_tsl14s.py</code>, <code>analysis/device_isl28208.py</code>).</p>
{checks_table(_of(v.checks, 'tsl14s.') + _of(v.checks, 'isl28208.'))}
{_bandpass_section(v)}
<h2>3. Difference amplifier (3.5), (3.6)</h2>
<p>DC sweeps of V2, V1 and the common mode (both inputs together) around mid-rail. CMRR = |Ad|/|Acm| with
Ad = (a2 - a1)/2. With exactly matched resistors the common-mode gain left is the op-amp's own (assumed) CMRR
times the stage's noise gain and the attenuation R4/(R3+R4); resistor tolerances are the subject of a later
analysis.</p>
{checks_table(_of(v.checks, 'diffamp.'))}
{_estimator_section(v)}
<h2>5. The band-pass stage inside the whole chain</h2>
<p>The right channel of the 4-photodiode chain, measured as v(bp_right)/v(pd_right) with light on that
photodiode only: the same check as section 2, on the chain netlist.</p>
{checks_table(_of(v.checks, 'chain4_bandpass.'))}
{_sensitivity_section(sensitivity)}
{beyond_section(v, figure_html, checks_table) if "noise" in v.data else ""}
{''.join(extra_sections)}
<h2>Timing</h2><table>{''.join(f'<tr><td class=l>{html.escape(k)}</td><td>{t:.2f} s</td></tr>' for k, t in v.timings.items())}</table>
</body></html>"""
    (out / "index.html").write_text(body)
    return out / "index.html", out / "checks.json"
