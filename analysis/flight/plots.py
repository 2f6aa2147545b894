"""Figures of the flight-control part. Each function takes computed data and returns a Figure
on an Agg canvas; nothing here computes a result or writes a file."""

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["roll_bode", "roll_poles", "spice_loops", "spice_fafb", "ocellar_loop_trials"]


def _figure(width, height):
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def roll_bode(st, omega):
    """Fig. 4.25's model curves: magnitude and phase of S_i, T and G_A; the second route dotted."""
    from bioflight.models.flight import roll
    fig = _figure(10, 5.0)
    mag, ph = fig.subplots(2, 1, sharex=True)
    s = 1j * omega
    ga = roll.actuator()
    for label, sys, other, color in (("S_i (4.57)", st.loop.S_i, st.si_poly, "C0"),
                                     ("T (4.58)", st.loop.T, st.t_poly, "C1"), ("G_A (4.60)", ga, None, "C2")):
        h = sys(s)
        mag.semilogx(omega, 20 * np.log10(np.abs(h)), color=color, lw=1.4, label=label)
        ph.semilogx(omega, np.degrees(np.unwrap(np.angle(h))), color=color, lw=1.4)
        if other is not None:
            g = other(s)
            mag.semilogx(omega, 20 * np.log10(np.abs(g)), ":", color="k", lw=0.8)
            ph.semilogx(omega, np.degrees(np.unwrap(np.angle(g))), ":", color="k", lw=0.8)
    mag.set_ylabel("magnitude (dB)")
    ph.set_ylabel("phase (deg)")
    ph.set_xlabel("omega (rad/s)")
    for ax in (mag, ph):
        ax.grid(alpha=0.3, which="both")
    mag.legend(fontsize=8, title="solid: interconnection; dotted: polynomial form", title_fontsize=7)
    return fig


def roll_poles(st):
    """Open-loop poles of G_A and the closed loop's, by both routes."""
    fig = _figure(6, 4.2)
    ax = fig.subplots()
    ax.scatter(st.ga_poles.real, st.ga_poles.imag, marker="x", s=60, color="C3", label="G_A (4.60), open loop")
    ax.scatter(st.poles_poly.real, st.poles_poly.imag, marker="o", s=60, facecolors="none", edgecolors="C0",
               label="closed loop, roots of the polynomial")
    ax.scatter(st.poles_ss.real, st.poles_ss.imag, marker="+", s=60, color="k", label="closed loop, interconnection")
    ax.axvline(0, color="0.5", lw=0.8)
    ax.set_xlabel("real (1/s)")
    ax.set_ylabel("imaginary (rad/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def spice_loops(st):
    """The closed loops' step and impulse, ngspice (solid) over python-control (dotted), and the difference."""
    fig = _figure(10, 5.2)
    axes = fig.subplots(2, 2, sharex=True)
    for col, case in enumerate(("step", "impulse")):
        ax, err = axes[0, col], axes[1, col]
        for plant, color in (("roll", "C0"), ("lateral", "C1")):
            a, b = np.atleast_2d(st.spice[(plant, case)])[-1], np.atleast_2d(st.python[(plant, case)])[-1]
            ax.plot(st.t, a, color=color, lw=1.3, label=f"{plant}: phi, ngspice")
            ax.plot(st.t, b, ":", color="k", lw=0.8)
            err.plot(st.t, (a - b) / np.max(np.abs(b)), color=color, lw=0.8)
        ax.set_title(f"{case} ({'phi_r' if case == 'step' else 'd_i'})", fontsize=9)
        err.set_xlabel("t (s)")
        err.set_ylabel("difference / peak")
        for x in (ax, err):
            x.grid(alpha=0.3)
    axes[0, 0].set_ylabel("phi (rad)")
    axes[0, 0].legend(fontsize=7, title="dotted: python-control", title_fontsize=7)
    return fig


def spice_fafb(st):
    """Roll after the actuator pulse and position after the gust in each loop: ngspice solid, python dotted."""
    fig = _figure(10, 3.8)
    axes = fig.subplots(1, 2)
    colors = {"nominal": "C0", "fafb": "C1", "fafb_lag": "C2"}
    for ax, case, label in zip(axes, ("pulse", "gust"), ("phi (rad), actuator pulse", "y (m), lateral gust")):
        for name, color in colors.items():
            ax.plot(st.t, st.spice[(name, case)], color=color, lw=1.3, label=name.replace("_", " ") + ", ngspice")
            ax.plot(st.t, st.python[(name, case)], ":", color="k", lw=0.8)
        ax.set_ylabel(label)
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, title="dotted: python-control", title_fontsize=7)
    return fig


def ocellar_loop_trials(st):
    """Fig. 4.2/4.3 of the model: each damped configuration's trials in ngspice, their band and mean."""
    fig = _figure(10, 4.0)
    ax = fig.subplots()
    colors = {"gyro": "C0", "ocelli": "C1", "ocelli_of": "C2"}
    for c, color in colors.items():
        deg = np.degrees(st.trials[c])
        ax.fill_between(st.t, deg.min(axis=0), deg.max(axis=0), color=color, alpha=0.2, lw=0)
        ax.plot(st.t, deg.mean(axis=0), color=color, lw=1.5, label=f"{c.replace('_', '-')}: mean of {len(deg)}")
    ax.axhspan(-2, 2, color="0.85", zorder=0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("phi (deg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="band: the trials' extremes; grey: +-2 deg", title_fontsize=7)
    return fig
