"""Figures of the INDI and FAFB-region study (analysis/flight/indi.py). Each function takes the computed
:class:`~bioflight.analysis.flight.indi.IndiStudy` and returns a Figure on an Agg canvas; nothing here
computes a result or writes a file."""

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure

__all__ = ["region_map", "impulse_compare"]

#: unstable, worse, noise outweighs, helps (analysis/flight/indi.py CODES)
CODE_COLOURS = ("#d9544d", "#f0b84d", "#c9a0dc", "#7bbf6a")


def _figure(width, height):
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _edges(x):
    x = np.asarray(x, dtype=float)
    mid = (x[1:] + x[:-1]) / 2
    first = x[0] - (mid[0] - x[0]) if len(x) > 1 else x[0] - 0.5
    last = x[-1] + (x[-1] - mid[-1]) if len(x) > 1 else x[-1] + 0.5
    return np.concatenate([[first], mid, [last]])


def region_map(st):
    """FAFB's (gamma, delay) map, pure delay and with the 50 Hz pole: each cell's class (Pade loop),
    the exact delay's boundary, contours of the disk margin at the actuator input, the design gain."""
    from bioflight.analysis.flight.indi import CODES
    fig = _figure(11, 4.2)
    axes = fig.subplots(1, 2, sharey=True)
    cmap = ListedColormap(CODE_COLOURS)
    norm = BoundaryNorm(np.arange(-0.5, 4.5), cmap.N)
    taus_ms = 1000 * np.asarray(st.taus)
    for ax, filtered in zip(axes, (False, True)):
        r = st.region[filtered]
        ax.pcolormesh(_edges(st.gains), _edges(taus_ms), r["code"], cmap=cmap, norm=norm, shading="flat")
        if len(st.gains) > 1 and len(taus_ms) > 1 and np.isfinite(r["alpha"]).sum() > 3:
            cs = ax.contour(st.gains, taus_ms, np.nan_to_num(r["alpha"], nan=0.0), levels=[0.2, 0.5, 1.0],
                            colors="k", linewidths=0.8)
            ax.clabel(cs, fmt="alpha %.1f", fontsize=7)
        tm = 1000 * np.asarray(st.tau_max[filtered])
        ok = np.isfinite(tm) & (tm > 0)
        if filtered and np.any(ok):
            ax.plot(st.gains[ok], tm[ok], "w-", lw=2.2)
            ax.plot(st.gains[ok], tm[ok], "k--", lw=1.0, label="exact delay: first crossing")
        elif not filtered:
            ax.axvline(1.0 / st.k, color="k", ls="--", lw=1.0, label="exact delay: gamma k = 1 (neutral)")
        ax.axvline(1.0, color="0.2", ls=":", lw=1.0, label="design gain (4.41)")
        ax.set_xlabel("FAFB gain gamma")
        ax.set_title("pure delay (Pade)" if filtered is False else "delay and the sensors' 50 Hz pole", fontsize=10)
        ax.set_ylim(taus_ms[0] - 2, taus_ms[-1] + 2)
        ax.legend(fontsize=7, loc="upper right")
    axes[0].set_ylabel("delay in the accelerometer path (ms)")
    handles = [axes[1].scatter([], [], marker="s", s=60, color=c, label=CODES[i]) for i, c in enumerate(CODE_COLOURS)]
    fig.legend(handles=handles, loc="outside lower center", ncol=4, fontsize=8)
    return fig


def impulse_compare(st, conditions):
    """Roll after the actuator impulse (scaled to table 4.4's nominal peak) for the four loops, one
    panel per (tau, filter) condition of the study."""
    import math
    fig = _figure(5 * len(conditions), 3.8)
    axes = np.atleast_1d(fig.subplots(1, len(conditions), sharey=True))
    nominal = st.compare[("nominal", 0.0, None)]
    for ax, (tau, hz) in zip(axes, conditions):
        t = nominal["t"]
        ax.plot(t, np.degrees(nominal["phi"]), color="C0", lw=1.4, label="nominal")
        for law, colour in (("static", "C1"), ("fafb", "C3"), ("indi", "C2")):
            row = st.compare.get((law, tau, hz))
            if row and row["stable"]:
                ax.plot(t, np.degrees(row["phi"]), color=colour, lw=1.2, label=law)
        ax.set_xlim(0, 3)
        ax.set_xlabel("t (s)")
        ax.set_title(f"{1000 * tau:.0f} ms" + (f", {hz:g} Hz pole" if hz else ", no pole"), fontsize=10)
        ax.grid(alpha=0.3)
        if math.isclose(tau, conditions[0][0]) and hz == conditions[0][1]:
            ax.legend(fontsize=8)
    axes[0].set_ylabel("roll (deg)")
    return fig
