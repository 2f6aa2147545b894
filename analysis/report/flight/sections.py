"""The flight-control part of the report: the 1-DOF roll loop of ch. 4.2.2.1 (issue 11, item 2).
Takes the computed :class:`analysis.flight.roll.RollStudy` and its checks."""

import math


from bioflight.analysis.flight import plots
from bioflight.analysis.flight.roll import AGREE, OMEGA
from bioflight.analysis.report.html import checks_table, esc, figure_html
from bioflight.models.flight import roll

__all__ = ["roll_section", "lateral_section", "fafb_section"]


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
                      for p in sorted(st.poles_poly, key=lambda z: (z.real, z.imag)))
    slow = min(st.poles_poly, key=lambda z: abs(z.real))
    return f"""<p>The roll loop of fig. 4.22 (<code>models/flight/roll.py</code>, python-control): G_P = 1/s^2 (4.54) from
roll acceleration to roll angle, the flight software's law u = {roll.K3:g} ({roll.K1:g} (phi_r - phi) - {roll.K2:g} s phi)
(4.55)/(4.56), the input disturbance d_i added to the command, and the identified actuator-aero model (4.60)
G_A = ({esc(_poly(roll.GA_NUM))}) / ({esc(_poly(roll.GA_DEN))}). S_i (4.57) and T (4.58) are built twice: by
interconnecting the blocks (G_P as two integrators, so that the derivative term reads the rate, K2 s phi = K2 p) and
from the polynomial forms on the right of (4.57)/(4.58); the two agree within {AGREE:g} over
{OMEGA[0]:g}-{OMEGA[-1]:g} rad/s.</p>
{figure_html(plots.roll_bode(st, OMEGA), "fig. 4.25 model", "S_i, T and G_A of the model (the fits of fig. 4.25, "
             "without its flight data): both routes")}
<p>G_A has two poles in the right half plane ({esc(', '.join(f'{p:.3g}' for p in st.ga_poles))}): the text's
"pair of unstable complex poles", counted also by the Routh array without computing a root. With the law the loop is
stable: closed-loop poles {esc(poles)}. The slowest, {slow.real:.3g}{slow.imag:+.3g}j, settles in about
{4 / abs(slow.real):.0f} s (4 time constants), in line with the long settling times of table 4.1. L = G_P G_A K3
(K1 + K2 s) circles -1 {abs(st.nyquist_count)} times counter-clockwise, once per unstable open-loop pole, as
Nyquist requires.</p>
<p>Margins of L: phase margin {pm:.1f} deg at {w_gain:.3g} rad/s; the loop is conditionally stable (G_A's unstable
poles): it goes unstable if its gain falls below {gm:.3g} times the nominal (at {w_phase:.3g} rad/s), a downward gain
margin of {20 * math.log10(1 / gm):.1f} dB. The balanced disk margin is alpha = {alpha:.3g}: any simultaneous gain
change within +-{dgm:.2g} dB and phase change within +-{dpm:.1f} deg keeps the loop stable.</p>
{figure_html(plots.roll_poles(st), "roll poles", "open-loop poles of G_A and the closed loop's, by both routes")}
{_delay_html(st)}
{checks_table(checks)}"""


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
                         for p in sorted(poles, key=lambda z: (z.real, z.imag)))
    return f"""<p>The reduced-order lateral model (4.61)-(4.63) (<code>models/flight/lateral.py</code>): x = (v, p, phi),
xdot = A x + B u + G d with table 4.3's parameters and g = {lat.GRAVITY:g} m/s^2. Its G is taken as the negative of A's
aerodynamic block, as the text says it assumes (the printed +L_p is the other sign; L_R's unit is rad/s^2/LSB, not
the table's m/s^2/LSB: <a href="#why-lateral-g-sign">why</a>).</p>
<table><tr><th class=l>parameter</th><th>value</th><th>Cramer-Rao bound</th><th class=l>unit as printed</th></tr>
{rows}</table>
<p>Open loop: eigenvalues {esc(listing(st.open_poly))} -- unstable, as the text says (two in the right half
plane). With the attitude law (4.56) closed around p and phi: {esc(listing(st.closed_poly))}. Each set is computed
twice, as eigenvalues (LAPACK, python-control's interconnection for the closed loop) and as the roots of the
characteristic polynomial written from the matrix entries. L_R is {st.l_r_db:.1f} dB; the peak of the 1-DOF fit's
|G_A| is {st.ga_peak_db:.1f} dB at {st.ga_peak_w:.3g} rad/s, the "alignment" the text points to.</p>
{checks_table(checks)}
"""


def fafb_section(st, checks):
    from bioflight.analysis.flight.fafb import GUST_S, T_END, reductions
    red = reductions(st)
    return f"""<p>Static force feedback (4.34) and force-adaptive feedback (4.40) with K_i = pinv(M B) (4.41) inside the
attitude law, on the lateral model (<code>models/flight/fafb.py</code>). The accelerometers read M xdot, which depends
on the command itself, so the inner loop is algebraic; solved, (1 + k) u = (1 + c k) u_r - K_i M (A x + B d_i + G d)
with k = K_i M B = {st.k:.6g} and c = 1 for FAFB, 0 for static feedback. Each closed loop is built from that solution
and again by python-control's <code>feedback</code> (which inverts the loop's I + D1 D2 itself); they agree.</p>
<p>What the solution says: FAFB removes at once {100 * (1 - 1 / (1 + st.k)):.0f} % of an actuator disturbance and
passes the command; static feedback removes the same share of the disturbance but cuts the command by as much
(the "less responsive" loop of (4.35)). After a unit actuator impulse the model's roll peak falls by
{red['impulse']['Mp']:.1f} % and its 2-norm by {red['impulse']['e2']:.1f} % (flights, table 4.4: 54 % and 48 %).
After a {GUST_S:g} s, 1 m/s lateral gust the lateral position's peak falls by {red['gust']['Mp']:.1f} % and its norm
({T_END:g} s) by {red['gust']['e2']:.1f} % (flights, table 4.5: 81 % and 82 %): with no position loop the vehicle
moves with the air whatever the inner loop does. <a href="#why-gust-rejection">Why the flights' gust numbers cannot come
from this loop, and what they would need</a>.</p>
{checks_table(checks)}"""
