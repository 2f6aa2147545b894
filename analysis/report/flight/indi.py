"""The report's section on FAFB's (gain, delay) region and INDI beside it, beyond the dissertation. Takes the
computed :class:`analysis.flight.indi.IndiStudy` and its checks."""

import math

import numpy as np

from bioflight.analysis.flight import indi_plots
from bioflight.analysis.flight.indi import CODES, MP_FLIGHT_DEG, NOISE_SIGMAS, NOISE_SOURCES, PRIMARY, reductions
from bioflight.analysis.report.html import checks_table, esc, figure_html, fmt

__all__ = ["indi_section"]


def _condition(tau, hz):
    return f"{1000 * tau:.0f} ms" + (f" + {hz:g} Hz" if hz else "")


def _table(st):
    head = ("<tr><th class=l>loop</th><th class=l>delay</th><th>impulse Mp</th><th>impulse 2-norm</th>"
            "<th>gust Mp</th><th>gust 2-norm</th>"
            + "".join(f"<th>roll noise rms, {esc(src)} (deg)</th>" for src in NOISE_SOURCES)
            + "<th>disk margin alpha</th><th>disk gain margin (dB)</th><th>disk phase margin (deg)</th></tr>")
    rows = []
    for (law, tau, hz), row in st.compare.items():
        d = st.disk[(law, tau, hz)]
        cond = "any" if law == "nominal" else _condition(tau, hz)
        if law in ("static", "fafb") and tau > 0 and not hz:
            cond += " (gamma k = 1: on the boundary, neutral)"
        if not row["stable"]:
            rows.append(f"<tr><td class=l>{esc(law)}</td><td class=l>{esc(cond)}</td>"
                        f"<td colspan={4 + len(NOISE_SOURCES)} class=l>unstable (or on the boundary)</td>"
                        f"<td>{fmt(d['rd'], 3)}</td><td>—</td><td>—</td></tr>")
            continue
        red = reductions(st, law, tau, hz)
        cells = [f"{red[k][m]:.1f} %" for k in ("impulse", "gust") for m in ("Mp", "e2")]
        noise = [fmt(math.degrees(row["sd_phi"][src]), 3) for src in NOISE_SOURCES]
        rows.append(f"<tr><td class=l>{esc(law)}</td><td class=l>{esc(cond)}</td>"
                    + "".join(f"<td>{c}</td>" for c in cells + noise)
                    + f"<td>{fmt(d['rd'], 3)}</td><td>{fmt(d['dgm'], 3)}</td><td>{fmt(d['dpm'], 3)}</td></tr>")
    return "<table>" + head + "".join(rows) + "</table>"


def _boundary_table(st):
    rows = "".join(f"<tr><td>{1000 * tau:.0f} ms</td><td>{b['pade']:.4f}</td><td>{b['exact']:.4f}</td></tr>"
                   for tau, b in st.boundary.items())
    return ("<table><tr><th>delay</th><th>largest stable gamma, Pade (bisection)</th>"
            f"<th>exact delay</th></tr>{rows}</table>")


def indi_section(st, checks):
    noise = ", ".join(f"{esc(src)} sd(pdot) = {sd[1]:.3g} rad/s^2, sd(vdot) = {sd[0]:.3g} m/s^2"
                      for src, sd in st.noise.items())
    counts = "; ".join(f"{'with the 50 Hz pole' if f else 'pure delay'}: " + ", ".join(
        f"{int(np.sum(st.region[f]['code'] == c))} {CODES[c]}" for c in CODES) for f in (False, True))
    budget = min(np.nanmin(st.region[f]["budget"]) for f in (False, True)
                 if np.isfinite(st.region[f]["budget"]).any())
    conds = [c for c in ((0.0, None), (0.016, 50.0)) if ("fafb",) + c in st.compare]
    figs = indi_plots.impulse_compare(st, conds) if conds else None
    impulse_html = figure_html(figs, "impulse responses", "Roll after the actuator impulse (nominal peak scaled to "
                               f"table 4.4's {MP_FLIGHT_DEG:g} deg) for the nominal, static, FAFB and INDI loops "
                               "(a law is drawn where it is stable): compare each law's peak and settling with the "
                               "nominal loop's, in each panel's delay and filter.") if figs else ""
    ind = st.indi
    stable_points = [st.region[f]["code"] > 0 for f in (False, True)]
    all_help = all(np.all(st.region[f]["code"][m] == 3) for f, m in zip((False, True), stable_points))
    helps = ("Wherever FAFB is stable it helps;" if all_help else
             "Not every stable point helps (see the counts);")
    indi_sync = ("stable at every delay" if max(ind["sup_sync"].values()) < 1 and ind["long_delay_unstable"] == 0
                 else "<b>not</b> stable at every delay")
    return f"""<p>Beyond the dissertation: FAFB as a gain sweep
u = u_r - gamma K_i (M xdot - M B u_r) with the accelerometer path delayed by up to the 12-20 ms loop period of
ch. 4.2.2.2 (a Pade approximation, order 6), with and without the sensors' 50 Hz pole, and the acceleration
estimate's noise; and the incremental form of today's INDI flight controllers, u = u_0 + K_i (nu - M xdot) with
nu = M B u_r and u_0 the controller's own command through the same delay and filter (synchronised), on the same
lateral model (<code>models/flight/indi.py</code>, <code>analysis/flight/indi.py</code>).</p>
<p>FAFB is INDI that takes the command u_r for the actuator's output u_0. With the actuator's own output and no delay
u cancels from both sides of INDI's law: it inverts exactly, u = u_r - K_i M (A x + G d) - d_i, the limit of FAFB as
gamma grows; with a synchronised delay the inner loop is gone (its u-paths cancel), so a delay only postpones the
cancellation. FAFB's inner loop 1 + gamma k e^(-s tau) stays: stable for gamma k &lt; 1 at any delay, neutral at the
design gain gamma = 1 without the filter.</p>
<p>Noise: the bound's sd of the estimate (the accelerometer work's arrays, one pole at 50 Hz): {noise}. The roll rms it
causes is computed by the Lyapunov equation and checked by quadrature and a seeded simulation. A point "helps" when
it is stable and the roll peak after the impulse plus {NOISE_SIGMAS:g} sd of that noise ({esc(PRIMARY)} array) stays
below the nominal peak ({MP_FLIGHT_DEG:g} deg, table 4.4). Counts over the grid ({len(st.gains)} gains x
{len(st.taus)} delays): {esc(counts)}. {helps} the noise would have to be
{budget:.0f} times the {esc(PRIMARY)} array's before it outweighed the disturbance reduction at any stable point.</p>
{figure_html(indi_plots.region_map(st), "FAFB region", "FAFB's class over gain and delay (Pade loop), the exact "
             "delay's boundary (dashed), disk-margin contours at the actuator input, the design gain (dotted): the "
             "Pade regions' edge should follow the exact boundary, and the design gain shows how much delay it "
             "tolerates.", checks=[c for c in checks if ".region." in c.name or "delay_boundary" in c.name])}
{_boundary_table(st)}
<p>INDI (unit gain, synchronised): {indi_sync} -- the delay channel's |G| peaks at
{ind['sup_sync'][None]:.3g} {"&lt;" if ind['sup_sync'][None] < 1 else "&ge;"} 1; its gain may go up to lambda = {ind['gain_boundary']:.4g} (2/k) with 16 ms. Not
synchronised (u_0 filtered but not delayed) it is stable only up to {1000 * ind['desync_exact']:.3g} ms (pi/(2 w_f) =
{1000 * ind['desync_analytic']:.3g} ms for the inner loop alone). After the impulse its roll peak is about L_R tau per
unit impulse: the cancellation arrives one delay late.</p>
<p>The four loops on the same plant and disturbances (reductions against the nominal loop; disk margins balanced, at
the actuator input, from the closed loop's input sensitivity; every one also computed with the loop cut there):</p>
{_table(st)}
{impulse_html}
{checks_table(checks)}"""
