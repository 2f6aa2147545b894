"""The flight-control part of the report: the 1-DOF roll loop of ch. 4.2.2.1.
Takes the computed :class:`analysis.flight.roll.RollStudy` and its checks."""

import math

from bioflight.analysis.flight import plots
from bioflight.analysis.flight.roll import AGREE, OMEGA, canonical_poles, rhp_count
from bioflight.analysis.report.html import checks_table, esc, figure_html
from bioflight.models.flight import roll

__all__ = ["roll_section", "lateral_section", "fafb_section", "sixdof_section", "spice_loops_section", "spice_fafb_section", "ocellar_loop_section", "sampled_section"]


def _poly(c):
    terms = []
    n = len(c) - 1
    for k, a in enumerate(c):
        p = n - k
        terms.append(f"{a:g}" + (f" s^{p}" if p > 1 else " s" if p == 1 else ""))
    return " + ".join(terms).replace("+ -", "- ")


def roll_section(st, checks):
    gm, pm, w_phase, w_gain = st.margins
    alpha, dgm, dpm = st.disk
    poles = ", ".join(f"{p.real:.3g}{p.imag:+.3g}j" if abs(p.imag) > 1e-9 else f"{p.real:.3g}"
                      for p in canonical_poles(st.poles_poly))
    slow = min(st.poles_poly, key=lambda z: (abs(z.real), z.imag))
    settle = _settling_sentence(st, slow)
    return f"""<p>The roll loop of fig. 4.22 (<code>models/flight/roll.py</code>, python-control): G_P = 1/s^2 (4.54) from
roll acceleration to roll angle, the flight software's law u = {roll.K3:g} ({roll.K1:g} (phi_r - phi) - {roll.K2:g} s phi)
(4.55)/(4.56), the input disturbance d_i added to the command, and the identified actuator-aero model (4.60)
G_A = ({esc(_poly(roll.GA_NUM))}) / ({esc(_poly(roll.GA_DEN))}). S_i (4.57) and T (4.58) are built twice: by
interconnecting the blocks (G_P as two integrators, so that the derivative term reads the rate, K2 s phi = K2 p) and
from the polynomial forms on the right of (4.57)/(4.58); the two agree within {AGREE:g} over
{OMEGA[0]:g}-{OMEGA[-1]:g} rad/s.</p>
{figure_html(plots.roll_bode(st, OMEGA), "fig. 4.25 model", "S_i, T and G_A of the model (the fits of fig. 4.25, "
             "without its flight data) by both routes, the interconnected blocks and the polynomial forms of "
             "(4.57)/(4.58): the two should lie on each other at every frequency.",
             checks=[c for c in checks if c.name.endswith("_two_ways")], bode=True)}
<p>G_A has two poles in the right half plane ({esc(', '.join(f'{p:.3g}' for p in st.ga_poles))}): the text's
"pair of unstable complex poles", counted also by the Routh array without computing a root. With the law the loop is
{"stable" if not rhp_count(st.poles_poly) else "<b>unstable</b>"}: closed-loop poles {esc(poles)}.
{settle} L = G_P G_A K3
(K1 + K2 s) circles -1 {abs(st.nyquist_count)} times counter-clockwise, once per unstable open-loop pole, as
Nyquist requires.</p>
<p>Margins of L: phase margin {pm:.1f} deg at {w_gain:.3g} rad/s; the loop is conditionally stable (G_A's unstable
poles): it goes unstable if its gain falls below {gm:.3g} times the nominal (at {w_phase:.3g} rad/s), a downward gain
margin of {20 * math.log10(1 / gm):.1f} dB. The balanced disk margin is alpha = {alpha:.3g}: any simultaneous gain
change within +-{dgm:.2g} dB and phase change within +-{dpm:.1f} deg keeps the loop stable.</p>
{figure_html(plots.roll_poles(st), "roll poles", "Open-loop poles of G_A and the closed loop's, by both routes: "
             "G_A's unstable complex pair lies right of the imaginary axis, and every closed-loop pole should lie "
             "left of it, the two routes' markers on each other.",
             checks=[c for c in checks if "rhp" in c.name or c.name.endswith(("poles_two_ways", "nyquist"))])}
{checks_table(checks)}"""


def _settling_sentence(st, slow):
    """What the slowest pole and the simulated impulse response say about settling, beside table 4.1
    (the sentence follows the numbers: the band and the table's times are read, not written in)."""
    from bioflight.analysis.flight.ocellar_loop import SETTLE_DEG, TABLE_4_1
    from bioflight.analysis.flight.roll import SETTLE_T_END
    table = sorted(v["ts"] for v in TABLE_4_1.values())
    tau = 1 / abs(slow.real) if slow.real else float("inf")
    ts = st.settling
    head = (f"The slowest pole, {slow.real:.3g} +- {abs(slow.imag):.3g}j, has a time constant of {tau:.2g} s "
            f"(four of them: {4 * tau:.2g} s)")
    if not math.isfinite(ts):
        return head + f"; after an actuator impulse the roll angle has not settled within {SETTLE_T_END:g} s."
    band = f"inside table 4.1's +-{SETTLE_DEG:g} deg band (taken about a peak of {TABLE_4_1['gyro']['Mp']:g} deg)"
    if ts < table[0] / 2:
        verdict = (f"far shorter than table 4.1's {table[0]:g}-{table[-1]:g} s, so the slow pole does not explain "
                   "the flights' settling (<a href=\"#why-table-4-1\">why</a>)")
    elif ts <= 2 * table[-1]:
        verdict = f"of the order of table 4.1's {table[0]:g}-{table[-1]:g} s"
    else:
        verdict = f"longer than table 4.1's {table[0]:g}-{table[-1]:g} s"
    share = "carries little of the response" if 4 * tau > 2 * ts else "sets the response's tail"
    return (head + f", but it {share}: after an actuator impulse the simulated roll angle stays {band} from "
            f"{ts:.2g} s on, {verdict}.")


def _delay_html(st):
    """The gain-delay boundary, when the study carries it (``st.delays``: {(tau, filtered): gamma})."""
    from bioflight.analysis.flight.fafb import DELAYS_S, FILTER_HZ
    delays = getattr(st, "delays", None)
    if not delays:
        return ""
    cells = "".join(f"<tr><td>{1000 * tau:.0f} ms</td><td>{delays[(tau, False)]:.4g}</td><td>{delays[(tau, True)]:.4g}"
                    "</td></tr>" for tau in (0.0,) + DELAYS_S)
    return f"""<h3>Beyond the dissertation: FAFB's gain against the loop delay</h3>
<p>u = u_r - gamma K_i (M xdot - M B u_r), the accelerometer path delayed by the loop's 12-20 ms (a Pade
approximation, all-pass) and, in the second column, low-passed by the sensors' own {FILTER_HZ:g} Hz pole. The largest
gamma that keeps the loop stable (bisection; the sweep ends at 3):</p>
<table><tr><th>delay</th><th>largest stable gamma, no filter</th><th>with the {FILTER_HZ:g} Hz pole</th></tr>{cells}
</table>
<p>Without delay the inner loop is algebraic and solved exactly: any gain of the sweep is stable. With any delay the
accelerometers see the command B u one delay late, so at high frequency the inner loop's gain is gamma K_i M B =
gamma and its phase turns round: it is stable only for gamma < 1/(K_i M B) = 1, and (4.41)'s design gain gamma = 1
sits on that boundary. What keeps a real vehicle stable is the sensors' and the actuators' roll-off: with the
{FILTER_HZ:g} Hz pole alone the boundary moves up only to the table's second column, so the design gain has little
margin left in gamma and a loop slower than about 20 ms loses it.</p>"""


def lateral_section(st, checks):
    from bioflight.models.flight import lateral as lat
    rows = "".join(f"<tr><td class=l>{esc(k)}</td><td>{v:g}</td><td>{crb:.2g}</td><td class=l>{esc(u)}</td></tr>"
                   for k, (v, crb, u) in lat.TABLE_4_3.items())

    def listing(poles):
        return ", ".join(f"{p.real:.3g}{p.imag:+.3g}j" if abs(p.imag) > 1e-9 else f"{p.real:.3g}"
                         for p in canonical_poles(poles))
    return f"""<p>The reduced-order lateral model (4.61)-(4.63) (<code>models/flight/lateral.py</code>): x = (v, p, phi),
xdot = A x + B u + G d with table 4.3's parameters and g = {lat.GRAVITY:g} m/s^2. Its G is taken as the negative of A's
aerodynamic block, as the text says it assumes (the printed +L_p is the other sign; L_R's unit is rad/s^2/LSB, not
the table's m/s^2/LSB: <a href="#why-lateral-g-sign">why</a>).</p>
<table><tr><th class=l>parameter</th><th>value</th><th>Cramer-Rao bound</th><th class=l>unit as printed</th></tr>
{rows}</table>
<p>Open loop: eigenvalues {esc(listing(st.open_poly))} -- {"unstable, as the text says" if rhp_count(st.open_poly)
else "stable, where the text says unstable"} ({rhp_count(st.open_poly)} in the right half plane). With the attitude law
(4.56) closed around p and phi: {esc(listing(st.closed_poly))}, {"stable" if not rhp_count(st.closed_poly) else
f"<b>unstable</b> ({rhp_count(st.closed_poly)} in the right half plane)"}. Each set is computed
twice, as eigenvalues (LAPACK, python-control's interconnection for the closed loop) and as the roots of the
characteristic polynomial written from the matrix entries. L_R is {st.l_r_db:.1f} dB; the peak of the 1-DOF fit's
|G_A| is {st.ga_peak_db:.1f} dB at {st.ga_peak_w:.3g} rad/s, the "alignment" the text points to.</p>
{checks_table(checks)}
"""


def fafb_section(st, checks):
    from bioflight.analysis.flight.fafb import GUST_S, T_END, TABLE_4_4, TABLE_4_5, reductions
    red = reductions(st)
    return f"""<p>Static force feedback (4.34) and force-adaptive feedback (4.40) with K_i = pinv(M B) (4.41) inside the
attitude law, on the lateral model (<code>models/flight/fafb.py</code>). The accelerometers read M xdot, which depends
on the command itself, so the inner loop is algebraic; solved, (1 + k) u = (1 + c k) u_r - K_i M (A x + B d_i + G d)
with k = K_i M B = {st.k:.6g} and c = 1 for FAFB, 0 for static feedback. Each closed loop is built from that solution
and again by python-control's <code>feedback</code> (which inverts the loop's I + D1 D2 itself); they agree.</p>
<p>What the solution says: FAFB removes at once {100 * (1 - 1 / (1 + st.k)):.0f} % of an actuator disturbance and
passes the command; static feedback removes the same share of the disturbance but cuts the command by as much
(the "less responsive" loop of (4.35)). After a unit actuator impulse the model's roll peak falls by
{red['impulse']['Mp']:.1f} % and its 2-norm by {red['impulse']['e2']:.1f} % (flights, table 4.4: {TABLE_4_4['Mp']:g} % and
{TABLE_4_4['e2']:g} %).
After a {GUST_S:g} s, 1 m/s lateral gust the lateral position's peak falls by {red['gust']['Mp']:.1f} % and its norm
({T_END:g} s) by {red['gust']['e2']:.1f} % (flights, table 4.5: {TABLE_4_5['Mp']:g} % and {TABLE_4_5['e2']:g} %): with
no position loop the vehicle
moves with the air whatever the inner loop does. <a href="#why-gust-rejection">Why the flights' gust numbers cannot come
from this loop, and what they would need</a>.</p>
{_delay_html(st)}
{_shape_html(st)}
{checks_table(checks)}"""


def _shape_html(st):
    """FAFB's reductions for each disturbance shape and window (``st.shapes``), when computed."""
    from bioflight.analysis.flight.fafb import WINDOWS_S
    shapes = getattr(st, "shapes", None)
    if not shapes:
        return ""
    from bioflight.analysis.flight.fafb import REDUCTION_BAND
    head = "".join(f"<th>{w:g} s: peak</th><th>{w:g} s: norm</th>" for w in WINDOWS_S)
    pulses = [v[m] for (kind, _, _), v in shapes.items() if kind == "pulse" for m in ("Mp", "e2")]
    share = 100 * (1 - 1 / (1 + st.k))
    near = all(abs(x - share) <= REDUCTION_BAND for x in pulses)
    pulse_text = ("The actuator pulse's reductions stay within " f"{REDUCTION_BAND:g} points of the algebraic loop's "
                  f"{share:.0f} % for every shape and window: a long pulse lets the attitude loop answer first and FAFB's share "
                  "falls a little." if near else
                  f"The actuator pulse's reductions leave the algebraic loop's {share:.0f} % by more than {REDUCTION_BAND:g} "
                  "points for some shapes or windows (see the check).")
    widths = sorted({w for (k, w, _) in shapes if k == "gust"})
    norms = [[shapes[("gust", w, win)]["e2"] for win in WINDOWS_S] for w in widths]
    shrinks = all(a >= b for row in norms for a, b in zip(row, row[1:]))
    small = all(abs(v[m]) < REDUCTION_BAND for (k, _, _), v in shapes.items() if k == "gust" for m in ("Mp", "e2"))
    gust_text = ("The gust's " + ("stay below " if small else "do not all stay below ") + f"{REDUCTION_BAND:g} per cent"
                 + (" and shrink as the window grows, since the drift with the air, which no inner loop removes, fills "
                    "more of the norm." if shrinks else "; they do not shrink with the window everywhere."))
    rows = ""
    for kind, label in (("pulse", "actuator pulse"), ("gust", "lateral gust")):
        for width in sorted({w for (k, w, _) in shapes if k == kind}):
            cells = "".join(f"<td>{shapes[(kind, width, win)]['Mp']:.1f}</td><td>{shapes[(kind, width, win)]['e2']:.1f}</td>"
                            for win in WINDOWS_S)
            name = "impulse" if width == 0 else f"{width:g} s"
            rows += f"<tr><td class=l>{label}, {name}</td>{cells}</tr>"
    return f"""<h3>How the reductions depend on the disturbance and the window</h3>
<p>The flights report one disturbance each; the model can vary them. FAFB's reductions (per cent, against the nominal
loop) for actuator pulses of unit area and growing length, and for 1 m/s lateral gusts of growing length, each
measured over three windows:</p>
<table><tr><th class=l>disturbance</th>{head}</tr>{rows}</table>
<p>{pulse_text} {gust_text}</p>"""


def sixdof_section(st, checks):
    """The generic 6-DOF quadrotor of ch. 4.2.1 and appendix A."""
    from bioflight.analysis.flight import sixdof_plots
    from bioflight.analysis.flight.sixdof import DOUBLET_RAD, GUST_AT, NOISE_SD, detuning
    from bioflight.models.flight import sixdof as sd
    p = st.model.params
    rows = "".join(f"<tr><td class=l>{esc(k)}{' (read as ' + sd.TABLE_READING[k] + ')' if k in sd.TABLE_READING else ''}"
                   f"</td><td>{v:g}</td></tr>" for k, v in p.items())
    worst = max(float(c.measured) for c in checks if c.name.endswith(".two_ways"))
    wl = 5.0 / math.sqrt(sd.SHAPING_GAIN ** 2 - 1)
    return f"""<p>The small-perturbation model (4.10)-(4.15) (<code>models/flight/sixdof.py</code>): eight states
(u, v, w, p, q, r, phi, theta), four commands, six gust states, y = (p, q, r, phi, theta), the accelerometers reading
M xdot, the attitude controller K_o of (4.15). Table 4.2 prints L_v and M_u, for which (4.14) has no place; they are
read as the roll and pitch damping L_p and M_q (<a href="#why-table-4-2-names">why</a>).</p>
<table><tr><th class=l>table 4.2</th><th>value</th></tr>{rows}</table>
<p>Five loops: the nominal attitude loop (fig. 4.5), static force feedback u = u_r - K_i M xdot (fig. 4.7), FAFB
u = u_r - K_i (M xdot - M B u_r) with K_i = pinv(M B) (4.40)/(4.41), and FAFB with K_i shaped by a low-pass or a
high-pass filter (figs 4.16/4.17). The text gives the filters only by two numbers, 0 dB at 5 rad/s and a largest gain
of 10; they are taken as first order: 10 / (s/{wl:.3g} + 1) and 10 (s/{5.0 * math.sqrt(sd.SHAPING_GAIN ** 2 - 1):.3g})
/ (s/{5.0 * math.sqrt(sd.SHAPING_GAIN ** 2 - 1):.3g} + 1).</p>
<p><b>Appendix A checked.</b> T_o, S_o G_Md and S_o G_Mn of every loop are computed twice: from the manipulated forms
(A.10), (A.11), (A.14) (with M B set to zero for static feedback, (A.15)/(A.16), and K_i = 0 for the nominal loop,
(4.22)) evaluated at each frequency with P = s (sI - A)^-1 B and H = s (sI - A)^-1 G, and from the blocks
interconnected in python-control, the algebraic inner loop closed by <code>feedback</code>. The largest relative
difference over 0.01-1000 rad/s, over all maps and loops, is {worst:.1e}: the appendix's block algebra is right.</p>
{figure_html(sixdof_plots.singular_values(st), "figs 4.10, 4.15, 4.16 model", "Largest singular values of T_o and "
             "S_o G_Md for each loop: appendix A's closed-loop maps (solid) should lie on the interconnected blocks "
             "(dotted) at every frequency, and FAFB's S_o G_Md sits below the nominal loop's.",
             checks=[c for c in checks if c.name.endswith("two_ways") or "disturbance" in c.name], bode=True)}
<p><b>What the solved inner loop predicts, and the text's claims.</b> With K_i M B = I the accelerometer loop is
algebraic; solved, (1 + F) u = (1 + c F) u_r - F K_i M (A x + G d). FAFB therefore leaves |1/(1 + F(jw))| of a gust
at every frequency (a half without shaping: the "downward shift across all frequencies" of fig. 4.15) and passes the
command; the natural derivatives shrink by the same factor, which moves the slowest closed-loop pole by
{100 * detuning(st.model):.1f} % and is all that separates the measured share from the prediction. Static feedback
halves the disturbance and the command together: at high frequency it rejects half, at low frequency nothing, and its
tracking bandwidth falls (fig. 4.10's slower response). The shaping filters move the rejection band as fig. 4.16
says, without touching T_o. At low frequency FAFB's T_o is closer to 0 dB than the nominal loop's only in the yaw
channel, and there by less than a tenth of a dB.</p>
{figure_html(sixdof_plots.time_histories(st), "figs 4.10/4.15/4.16/4.19 model", f"Roll through a {DOUBLET_RAD:g} rad "
             f"doublet in phi_r and a roll-gust impulse on d_p at {GUST_AT:g} s (sized so the nominal peak is half the "
             f"doublet), and FAFB with white noise of sd {NOISE_SD:g} on every accelerometer channel: FAFB should "
             "follow the doublet like the nominal loop and take the gust with a smaller peak.",
             checks=[c for c in checks if "tracking" in c.name])}
<p><b>Noise (4.48).</b> sigma_max(S_o G_Mn) rolls off at {st.noise_corner:.3g} rad/s, the pole of the yaw loop,
which carries the largest noise gain (the text: "approximately 1 rad/s"). Roll and pitch pass less noise and roll off
near their own natural frequency.</p>
{figure_html(sixdof_plots.noise_singular_values(st), "fig. 4.19 model", "Largest singular value of S_o G_Mn, the "
             "accelerometer noise reaching the outputs: it should roll off at the yaw loop's pole, the corner the "
             "check computes.", checks=[c for c in checks if c.name.endswith("noise_corner")])}
{figure_html(sixdof_plots.shaping_bode(st), "fig. 4.17 model", "The two shaping filters (first order, an "
             "assumption: the text gives only their shape): look at where each passes and where it cuts the "
             "accelerometer feedback.")}
{checks_table(checks)}"""


def spice_loops_section(st, checks):
    """The flight models as native-element netlists in ngspice, beyond the dissertation."""
    from bioflight.analysis.flight.spice_loops import AGREE_PEAK, TMAX
    return f"""<p>The 1-DOF roll plant (G_A (4.60) in controllable canonical form, then G_P = 1/s^2), the 2-DOF lateral
plant (4.62) and the law (4.56) as SPICE subcircuits (<code>spice/flight/flight.lib</code>, written by
<code>models/flight/netlists.py</code> from the same parameters as the python models): each state a 1 F capacitor fed
by voltage-controlled current sources, the outputs behavioural sums. XSPICE's <code>s_xfer</code> is not used: it is
first-order accurate in time. The closed loops' step in phi_r and impulse in d_i (the state jump B set by
<code>.ic</code>) run in ngspice with a {TMAX * 1e3:g} ms largest step; the open plants' responses by
<code>.ac</code> (which holds the unstable plants: it solves the linear equations at each frequency). The limit is
{AGREE_PEAK:g} of the peak.</p>
{figure_html(plots.spice_loops(st), "flight loops in ngspice", "Closed-loop phi in ngspice and python-control: the "
             "curves should lie on each other, and their difference, as a fraction of the peak, stay below the "
             "checks' limit.", checks=checks)}
{checks_table(checks)}"""


def spice_fafb_section(st, checks):
    """FAFB's inner loop (4.40) in ngspice, algebraic and lagged."""
    from bioflight.analysis.flight.fafb import GUST_S, TABLE_4_4, TABLE_4_5
    from bioflight.analysis.flight.spice_fafb import PULSE_S, reduction
    from bioflight.models.flight.fafb import SENSOR_POLE_HZ
    pulse = reduction(st.spice[("nominal", "pulse")], st.spice[("fafb", "pulse")], st.t)
    gust = reduction(st.spice[("nominal", "gust")], st.spice[("fafb", "gust")], st.t)
    return f"""<p>The inner loop (4.40) with K_i = pinv(M B) as one behavioural source in the lateral loop
(<code>fafb_inner</code> in <code>spice/flight/flight.lib</code>): u = u_r - K_i (M xdot - M B u_r), with M xdot the
plant's own (vdot, pdot) outputs, which depend on u. ngspice solves that algebraic loop with the rest of the circuit's
equations, as the python model solves it by hand. A second version (<code>fafb_inner_lag</code>) passes the estimate
through the sensors' {SENSOR_POLE_HZ:g} Hz pole first. Each loop gets table 4.4's actuator disturbance (a {PULSE_S * 1e3:g}
ms pulse of unit area: a source cannot be a Dirac impulse) and table 4.5's {GUST_S:g} s, 1 m/s gust; python-control's
closed loops get the same inputs. From the ngspice waveforms FAFB lowers the roll peak by {pulse['Mp']:.1f} % and its
norm by {pulse['e2']:.1f} % (flights: {TABLE_4_4['Mp']:g} %, {TABLE_4_4['e2']:g} %), and the gust's position peak by
{gust['Mp']:.1f} % and norm by {gust['e2']:.1f} % (flights: {TABLE_4_5['Mp']:g} %, {TABLE_4_5['e2']:g} %;
<a href="#why-gust-rejection">why they differ</a>).</p>
{figure_html(plots.spice_fafb(st), "FAFB in ngspice", "Nominal, FAFB and FAFB through the sensors' pole, ngspice and "
             "python-control: each pair of curves should coincide.",
             checks=checks)}
{checks_table(checks)}"""


def ocellar_loop_section(st, checks):
    """The ocellar board flying in the roll loop, table 4.1."""
    from bioflight.analysis.flight import ocellar_loop as ol
    from bioflight.models.flight import damping
    from bioflight.models.gyro import MPU6000_DLPF3
    mine = {c: ol.metrics(st.t, st.trials[c]) for c in ol.DAMPED}
    head = "".join(f"<th>{m}</th>" for m in ol.METRIC_UNITS)
    rows = "".join(f"<tr><td class=l>{c.replace('_', '-')}</td>"
                   + "".join(f"<td>{mine[c][m]:.3g} <span class=muted>({ol.TABLE_4_1[c][m]:g})</span></td>"
                             for m in ol.METRIC_UNITS) + "</tr>" for c in ol.DAMPED)
    poles = ", ".join(f"{p.real:.3g}{p.imag:+.3g}j" for p in st.undamped_poles if p.real > 0)
    verdict = {c.name: c.passed for c in checks}
    two = all(v for k, v in verdict.items() if k.endswith("trials_two_ways"))
    eqs = verdict.get("flight.ocellar_loop.ocelli_linear.vs_equations", False)
    agree_text = ("they agree within the checks' limits" if two else "they do <b>not</b> agree (see the checks)") + (
        ", and without noise, with the scene's table replaced by the line of its 3 deg describing gain, the board in "
        "ngspice " + ("agrees" if eqs else "does <b>not</b> agree") + " with its own equations ((3.3), (3.5), the TSL14S "
        "pole).")
    undamped_text = f"is unstable (poles {esc(poles)})" if poles else "is stable"
    ranks = [c for c in checks if c.name.startswith("flight.ocellar_loop.rank.")]
    n_rank = sum(c.agreement == "differs" for c in ranks)
    words = {0: "", 1: " and one of the rankings", len(ranks): " and every ranking"}
    rank_text = words.get(n_rank, f" and {n_rank} of the {len(ranks)} rankings")
    s = st.setup
    return f"""<p>Table 4.1's flights in ngspice: for the ocelli D terms one deck holds the ocellar board's own exported
netlist, the roll plant of <code>spice/flight/flight.lib</code> (G_A (4.60), G_P = 1/s^2) and the law, with the roll
angle setting each photodiode's irradiance through the characterisation's scene table (an XSPICE <code>pwl</code> per
photodiode); the gyro loop's deck holds the plant, the gyro model and the law alone, since it reads no board.
The D term is the gyro model, the board's p_hat over its rate scale in this scene ({s.scale:.4g} V per rad/s: the
characterisation's, "normalised" as ch. 4.1.1 says), or (4.1) with f_c = {damping.FC:g} and an optic-flow model that
lags {damping.OF_LAG_DEG:g} deg at {damping.OF_LAG_OMEGA:g} rad/s (a first-order low-pass at
{damping.of_corner():.3g} rad/s; an assumption read off fig. 3.10). The law is (4.56)'s P and D gains (the text's
integral gain is not given). The actuator impulse is a {ol.PULSE_S * 1e3:g} ms pulse of {s.amplitude:.4g} counts,
sized so that the gyro loop's model peaks at table 4.1's {ol.TABLE_4_1['gyro']['Mp']:g} deg; the other peaks are
predictions. Each trial draws (seeded) a {ol.FLICKER_HZ:g} Hz flicker of depth {ol.FLICKER_DEPTH:g} with a random
phase, white luminance noise of relative sd {ol.LUMINANCE_NOISE:g} per photodiode and the gyro's rate noise (the
sizes are assumptions).</p>
<p>Every trial is run twice: in ngspice, and by a second route in python that holds the same linear parts exactly and
reads the same scene table at each sample; {agree_text} Without a D term the loop {undamped_text}, where the text calls
it marginally stable.</p>
<table><tr><th class=l>D term ({len(next(iter(st.trials.values())))} trials)</th>{head}</tr>{rows}</table>
<p class=muted>ngspice, and in brackets table 4.1. MSE over the {ol.T_END - ol.T_IMPULSE:g} s after the impulse,
MSE_tr over its first {ol.T_TRANSIENT:g} s, MSE_ss the rest, all of the mean trajectory (deg^2); var about the mean
(deg^2); Mp of the mean trajectory (deg); ts into +-{ol.SETTLE_DEG:g} deg (s). <a href="#why-table-4-1">Why the
numbers{rank_text} differ</a>.</p>
<p>The peaks' ordering hangs on a few milliseconds: the board's estimate lags the gyro model's, and a gyro read
{1000 * st.gyro_delay_match:.1f} ms late (the model's is {1000 * MPU6000_DLPF3.read_delay:g} ms) would give the gyro
loop the ocelli loop's peak. The text's ordering, ocelli below gyro, needs the flights' gyro reading to have reached
the law at least that much later than the ocelli's estimate; the text gives neither path's latency, and its fig. 3.10
(the ocelli leading the gyro by 50 deg) points that way (see the characterisation's phase comparison).</p>
<p>How much the assumptions carry. The noise sizes set the variances alone (the loop is linear in them: the
variance scales with the square of each noise's size) and leave the mean trajectory's peak and settling time as
they are. The optic-flow model's lag moves the ocelli-optic-flow loop (python model, noise-free):
{", ".join(f"{lag:g} deg: Mp {mp:.3g} deg, ts {ts:.3g} s" for lag, (mp, ts) in st.of_dependence.items())}.</p>
{figure_html(plots.ocellar_loop_trials(st), "table 4.1 in ngspice", "Roll after the actuator impulse, the trials' "
             "band and mean per D term (gyro, ocelli, ocelli-optic-flow): each mean should settle, and the band show "
             "how much the noisy trials spread around it.",
             checks=[c for c in checks if "trials" in c.name or "vs_equations" in c.name])}
{checks_table(checks)}"""


def sampled_section(st, checks):
    """The all-analog loop against the sampled one; flicker (beyond the dissertation)."""
    from bioflight.analysis.flight import sampled_loop as sl
    head = "".join(f"<th>{1000 * p:g} ms</th>" for p in sl.SAMPLE_PERIODS_S)

    def cell(sensor, p):
        if p is not None and not st.stable[(sensor, p)]:
            return "<td>unstable</td>"
        if (sensor, p) not in st.peak:
            return "<td>-</td>"
        return f"<td>{st.bandwidth[(sensor, p)]:.3g} / {20 * math.log10(st.peak[(sensor, p)]):.1f} dB</td>"
    rows = "".join(f"<tr><td class=l>{s.replace('_', '-')}</td>{cell(s, None)}"
                   + "".join(cell(s, p) for p in sl.SAMPLE_PERIODS_S)
                   + f"<td>{1000 * st.t_max[s]:.2f} ms</td></tr>" for s in sl.DAMPERS)
    fl = "".join(f"<tr><td class=l>{f:g} Hz</td><td>{st.d_ripple[f]:.2g}</td><td>{st.flicker[(f, None)]:.2g}</td>"
                 + "".join(f"<td>{st.flicker[(f, p)]:.2g} ({st.alias[(f, p)]:.3g} Hz)</td>" for p in st.flicker_periods)
                 + "".join(f"<td>{st.alias[(f, p)]:.3g} Hz</td>" for p in sl.PERIODS_S) + "</tr>" for f in sl.MAINS_HZ)
    d0, phi0 = sl.dc_alias_roll(st)
    return f"""<p>Ch. 3.1 proposes closing the roll loop in analog circuitry, with no sampling; the flights closed it in
software every 12-20 ms (ch. 4.2.2.2). The same loop (G_A (4.60), (4.56)'s gains, the D term from each sensor) is
compared closed continuously and sampled every T with the command held (the plant and the sensor on it discretised
exactly with the hold, the law applied to the samples). Disturbances at the actuator are attenuated where
|S| = |1/(1 + L)| &lt; 1/sqrt 2; the table gives the rejection bandwidth (rad/s, where |S| rises through -3 dB) and
the largest |S| (the amplification near crossover), and the longest period that keeps each loop stable (by the
sampled loop's poles; the hold as a half-period Pade delay gives the same within the check's 2 %). The analog ocelli
loop's |S| is also computed by ngspice's AC analysis of the deck with the board in it.</p>
<table><tr><th class=l>D term</th><th>analog</th>{head}<th>longest stable T</th></tr>{rows}</table>
<p>The rejection bandwidth hardly moves with sampling; what the hold's lag costs is the peak of |S|, and then
stability: with this G_A and these gains the ocelli loop already has little damping (its board lags the gyro), and
sampled slower than {1000 * st.t_max['ocelli']:.1f} ms it is unstable -- it needs the analog closure the text
proposes, or a faster loop than the flights' 12-20 ms. The gyro loop survives to {1000 * st.t_max['gyro']:.1f}
ms.</p>
<p><b>Mains flicker through the ocelli.</b> At level flight the scene gives the right and left photodiodes different
irradiances, so a flicker of depth {sl.FLICKER_DEPTH:g} on all of them is not cancelled by the roll row: the D term
carries a ripple (rad/s; the linear model, checked against ngspice's AC solve of the board). The analog loop passes
it to the roll angle at the flicker's frequency, where the plant has rolled off; a sampled loop sees it at the alias
|f - k/T|, closer to the loop's band:</p>
<table><tr><th class=l>flicker</th><th>D ripple (rad/s)</th><th>roll, analog (rad)</th>
{"".join(f"<th>roll, T = {1000 * p:g} ms (alias)</th>" for p in st.flicker_periods)}
{"".join(f"<th>alias at T = {1000 * p:g} ms</th>" for p in sl.PERIODS_S)}</tr>{fl}</table>
<p>Sampling at 50 Hz (20 ms) folds 100 Hz onto DC: the D term then holds an offset of up to {d0:.2g} rad/s, which
(4.56)'s loop turns into a roll offset of K2/K1 of it, {math.degrees(phi0):.2g} deg (its sign set by the flicker's
phase against the sampling clock, drifting as the two clocks do). The roll effects are small at this scene's contrast
and depth; an analog loop has no alias at all.</p>
{checks_table(checks)}"""
