"""Report section of the Monte Carlo identification (ch. 2.1.2): the identified C-bar, R
and P as tables beside the dissertation's (2.15), (2.17) and (2.20), the final C and M
beside (2.21) and (2.23), and the checks."""

from bioflight.analysis.ocellar.identification import plots as id_plots
from bioflight.analysis.report.html import checks_table, esc, figure_html, matrix_table
from bioflight.models.ocellar import dissertation_reference as ref

__all__ = ["identification_section"]


def _pair(ours, theirs, rows, cols, ours_bold, theirs_bold, label):
    """Our matrix and the dissertation's side by side; bold = passes both tests."""
    left = f"<p class=note>this project ({label})</p>{matrix_table(ours, rows, cols, 3, ours_bold)}"
    # (in the reading's subsection "this project" means this project's run under that reading)
    right = (f"<p class=note>dissertation ({label})</p>{matrix_table(theirs, rows, cols, 3, theirs_bold)}"
             if theirs is not None else "")
    box = "<div style='display:inline-block;margin-right:2em;vertical-align:top'>{}</div>"
    return "<div>" + box.format(left) + (box.format(right) if right else "") + "</div>"


def _reading_html(study):
    """The dissertation reading beside the printed numbers: angle columns, F, final C and M."""
    s = study.reading_settings
    out = [f"""<h3>The dissertation's numbers under the reading that reproduces its angle columns</h3>
<p><code>dissertation_reading()</code>: {s.frequency_hz:g} Hz, a first-order high-pass with wc =
{s.hpf_cutoff_rad_s:g} rad/s, Euler angles of the opposite sign to the body rates (euler_sign = {s.euler_sign:g}),
velocity and rate sines of {s.rate_amplitude:g} and angle sines of {s.angle_amplitude:g}; luminance in [0, 1].
What each printed number implies, and why no reading reproduces the scale, is worked through in
<code>docs/identification.md</code> and summarised under "Results that differ from the dissertation".</p>"""]
    for res in study.reading.values():
        labels = list(res.configuration.labels)
        rows = []
        for i, lab in enumerate(labels):
            for rate, angle in (("p", "phi"), ("q", "theta")):
                a, b = res.states.index(rate), res.states.index(angle)
                if abs(ref.C_BAR_2_15[i, a]) < 1.0:        # the entries (2.15) prints as rate gains
                    continue
                rows.append(f"<tr><td class=l>{esc(lab)}</td><td>{esc(rate)} / {esc(angle)}</td>"
                            f"<td>{res.C_bar[i, b] / res.C_bar[i, a]:.3g}</td>"
                            f"<td>{ref.C_BAR_2_15[i, b] / ref.C_BAR_2_15[i, a]:.3g}</td>"
                            f"<td>{res.P[i, b]:.3g}</td><td>{ref.P_2_20[i, b]:.3g}</td>"
                            f"<td>{res.P[i, a]:.3g}</td><td>{ref.P_2_20[i, a]:.3g}</td></tr>")
        out.append("<table><tr><th class=l>ocellus</th><th>rate / angle</th><th>c_angle / c_rate</th>"
                   "<th>printed (2.15)</th><th>F_angle</th><th>printed (2.20)</th><th>F_rate</th>"
                   "<th>printed (2.20)</th></tr>" + "".join(rows) + "</table>")
        finals = list(res.final_states)
        out.append(_pair(res.C_final, ref.C_2_21, labels, finals, None, None, "final C (2.21)"))
        out.append(_pair(res.M, ref.PITCH_FIRST_TO_PQ @ ref.M_2_23, finals, labels, None, None,
                         "M (2.22); (2.23) re-ordered to rows [p, q]"))
        pattern = abs(ref.C_2_21) > 0
        scale = float(abs(ref.C_2_21[pattern]).mean() / abs(res.C_final[pattern]).mean())
        out.append(f"<p>The printed C is {scale:.3g} times this reading's (the pattern and signs agree).</p>")
    return "\n".join(out)


def identification_section(study, checks):
    parts = []
    results = study.results
    for res in results.values():
        s = res.settings
        labels = list(res.configuration.labels)
        states = list(res.states)
        three = len(labels) == 3
        kept = ", ".join(res.states_passing) or "none"
        rejected = ", ".join(res.states_rejected) or "none"
        parts.append(f"""<h3>{esc(res.configuration.name)}</h3>
<p>{s.n_positions} random positions and headings (seed {s.seed}); each of the eight states excited alone with a
unit sine at {s.frequency_hz:g} Hz; normalised luminance through a {s.fov_deg:g} deg field with a cosine angular
response, high-passed by wc s/(s + wc) with wc = {s.hpf_cutoff_rad_s:g} rad/s. States passing both tests (R &le;
{s.r_threshold:g} and P &ge; {s.f_threshold:g}) in at least one ocellus: <b>{esc(kept)}</b>; rejected: {esc(rejected)}.
The final matrix keeps the columns {esc(', '.join(res.final_states))}. Runtime {res.runtime_s:.0f} s. Entries in bold
pass both tests.</p>""")
        bold = res.kept.tolist()
        parts.append(_pair(res.C_bar, ref.C_BAR_2_15 if three else None, labels, states, bold,
                           ref.C_BAR_2_15_BOLD.tolist(), "C-bar (2.15), I' in 1/s per unit state"))
        parts.append(_pair(res.R, ref.R_2_17 if three else None, labels, states, bold, ref.R_2_17_BOLD.tolist(),
                           "R, relative variance (2.16)-(2.17)"))
        parts.append(_pair(res.P, ref.P_2_20 if three else None, labels, states, bold, ref.P_2_20_BOLD.tolist(),
                           "P, mean partial F-ratio (2.18)-(2.20)"))
        finals = list(res.final_states)
        parts.append(_pair(res.C_final, ref.C_2_21 if three else None, labels, finals, None, None,
                           "final C (2.21), columns [p, q]"))
        m_theirs = (ref.PITCH_FIRST_TO_PQ @ ref.M_2_23) if three else None
        parts.append(_pair(res.M, m_theirs, finals, labels, None, None,
                           "M = pinv(C) (2.22); (2.23) re-ordered to rows [p, q]"))
        if three:
            parts.append(figure_html(id_plots.plot_gains_by_position(res), "gains by position (fig. 2.6)",
                                     "The identified gain of each state-output pair at each random position (cf. "
                                     "fig. 2.6), the line its mean: a state the identification keeps has gains that "
                                     "cluster about their mean, close against its size (a small relative variance "
                                     "R, (2.16)); a rejected one scatters widely about it.", checks=checks))
    parts.append(_reading_html(study))
    parts.append(checks_table(checks))
    return "\n".join(parts)
