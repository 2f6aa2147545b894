"""The flight-control part of the report: the 1-DOF roll loop of ch. 4.2.2.1 (issue 11, item 2).
Takes the computed :class:`analysis.flight.roll.RollStudy` and its checks."""

import math


from bioflight.analysis.flight import plots
from bioflight.analysis.flight.roll import AGREE, OMEGA
from bioflight.analysis.report.html import checks_table, esc, figure_html
from bioflight.models.flight import roll

__all__ = ["roll_section"]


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
{checks_table(checks)}"""
