"""Figures of the 6-DOF study (figs 4.10, 4.15-4.17, 4.19 of the model). Each takes the computed
study and returns a Figure; nothing here computes a result."""

import numpy as np

from bioflight.analysis.flight.plots import _figure
from bioflight.analysis.flight.sixdof import sigma_max

__all__ = ["singular_values", "noise_singular_values", "time_histories", "shaping_bode"]

STYLE = {"nominal": ("C0", "nominal (fig. 4.5)"), "static": ("C3", "static force feedback (fig. 4.7)"),
         "fafb": ("C1", "FAFB (4.40)"), "fafb_lowpass": ("C2", "FAFB, low-pass shaping"),
         "fafb_highpass": ("k", "FAFB, high-pass shaping")}


def _db(x):
    return 20 * np.log10(np.maximum(x, 1e-300))


def singular_values(st):
    """sigma_max of T_o and of S_o G_Md for every loop; appendix A's forms solid, the interconnection dotted."""
    fig = _figure(10, 4.2)
    axes = fig.subplots(1, 2)
    for ax, key, title in zip(axes, ("T_o", "SoGMd"), ("T_o (4.44)", "S_o G_Md (4.45)")):
        for name, (color, label) in STYLE.items():
            ax.semilogx(st.omega, _db(sigma_max(st.appendix[name][key])), color=color, lw=1.3, label=label)
            ax.semilogx(st.omega, _db(sigma_max(st.direct[name][key])), ":", color="0.3", lw=0.7)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("omega (rad/s)")
        ax.set_ylabel("largest singular value (dB)")
        ax.grid(alpha=0.3, which="both")
    axes[1].legend(fontsize=7, title="solid: appendix A; dotted: interconnection", title_fontsize=7)
    return fig


def noise_singular_values(st):
    """sigma_max of S_o G_Mn (4.48) for the loops with accelerometer feedback."""
    fig = _figure(6, 3.8)
    ax = fig.subplots()
    for name, (color, label) in STYLE.items():
        if name == "nominal":
            continue
        ax.semilogx(st.omega, _db(sigma_max(st.appendix[name]["SoGMn"])), color=color, lw=1.3, label=label)
    ax.set_xlabel("omega (rad/s)")
    ax.set_ylabel("largest singular value of S_o G_Mn (dB)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return fig


def time_histories(st):
    """Roll angle through the doublet and the gust for each loop, FAFB with noise; the pdot it reads."""
    fig = _figure(10, 5.6)
    top, bottom = fig.subplots(2, 1, sharex=True)
    for name, (color, label) in STYLE.items():
        top.plot(st.t, np.degrees(st.roll[name]), color=color, lw=1.1, label=label)
    top.plot(st.t, np.degrees(st.roll["fafb_noisy"]), color="C4", lw=0.7, alpha=0.8, label="FAFB, noisy estimate")
    top.set_ylabel("phi (deg)")
    top.legend(fontsize=7, ncol=2)
    bottom.plot(st.t, st.accel_roll["fafb_noisy"], color="C4", lw=0.5, alpha=0.8, label="with noise")
    bottom.plot(st.t, st.accel_roll["fafb"], color="C1", lw=1.0, label="without noise")
    # the gust's one-sample impulse would set the scale; show the doublet and the noise instead
    span = np.percentile(np.abs(st.accel_roll["fafb_noisy"]), 99.0)
    bottom.set_ylim(-2.5 * span, 2.5 * span)
    bottom.set_ylabel("pdot estimate, FAFB (clipped)")
    bottom.set_xlabel("t (s)")
    bottom.legend(fontsize=7)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    return fig


def shaping_bode(st):
    """Fig. 4.17: the two shaping filters' magnitude."""
    fig = _figure(6, 3.4)
    ax = fig.subplots()
    for kind, color in (("lowpass", "C2"), ("highpass", "k")):
        h = np.squeeze(st.filters[kind](1j * st.omega))
        ax.semilogx(st.omega, _db(np.abs(h)), color=color, lw=1.3, label=kind)
    ax.axhline(0, color="0.5", lw=0.7)
    ax.set_xlabel("omega (rad/s)")
    ax.set_ylabel("|F| (dB)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig
