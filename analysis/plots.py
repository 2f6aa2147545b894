"""Figures of the report. Each function takes computed data and returns a Figure;
nothing here simulates or writes files."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["bode_comparison", "matrix_comparison", "sensitivity_plot"]

plt.rcParams.update({"figure.dpi": 110, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3})


def bode_comparison(data, title):
    """SPICE and (3.3) overlaid, with the error panels and the characteristic frequencies."""
    w = data["w"]
    fig, axes = plt.subplots(4, 1, figsize=(7.5, 8.2), sharex=True,
                             gridspec_kw={"height_ratios": [3, 3, 1.4, 1.4]})
    mag, ph = axes[0], axes[1]
    mag.semilogx(w, 20 * np.log10(np.abs(data["ideal"])), color="0.2", lw=2.5, alpha=0.5, label="(3.3) from components")
    mag.semilogx(w, 20 * np.log10(np.abs(data["h"])), "--", color="C0", lw=1.2, label="SPICE (ISL28208 model)")
    f = data["analytic"]
    for key, color in (("wL", "C1"), ("wH", "C2"), ("wo", "C3")):
        mag.axvline(f[key], color=color, lw=0.8, ls=":", label=f"{key} = {f[key]:.1f} rad/s (3.4)")
    w_pk, pk = data["peak"]
    mag.plot([w_pk], [20 * np.log10(pk)], "v", color="C4", label=f"true peak {pk:.3f} at {w_pk:.0f} rad/s")
    mag.axhline(20 * np.log10(abs(f["Amax"])), color="C5", lw=0.8, ls="-.",
                label=f"|Amax| = Rf/Rs = {abs(f['Amax']):.1f} (3.4), never reached")
    mag.set_ylabel("|H| (dB)")
    mag.legend(fontsize=7, loc="lower right")
    mag.set_title(title)
    ph.semilogx(w, np.degrees(np.unwrap(np.angle(data["ideal"]))), color="0.2", lw=2.5, alpha=0.5)
    ph.semilogx(w, np.degrees(np.unwrap(np.angle(data["h"]))), "--", color="C0", lw=1.2)
    ph.set_ylabel("phase (deg)")
    axes[2].semilogx(w, data["err_db"], color="C0")
    axes[2].semilogx(w, 20 * np.log10(np.abs(data["loop"])), ":", color="C3", label="finite-GBW prediction")
    axes[2].axhspan(-0.05, 0.05, color="C2", alpha=0.1)
    axes[2].set_ylabel("err (dB)")
    axes[2].legend(fontsize=7)
    axes[3].semilogx(w, data["err_deg"], color="C0")
    axes[3].semilogx(w, np.degrees(np.angle(data["loop"])), ":", color="C3")
    axes[3].axhspan(-0.5, 0.5, color="C2", alpha=0.1)
    axes[3].set_ylabel("err (deg)")
    axes[3].set_xlabel("angular frequency (rad/s)")
    fig.tight_layout()
    return fig


def matrix_comparison(panels, title):
    """Heat maps of matrices side by side: panels = [(label, matrix, row labels, column labels)]."""
    fig, axes = plt.subplots(1, len(panels), figsize=(3.3 * len(panels), 2.6))
    axes = np.atleast_1d(axes)
    for ax, (label, m, rows, cols) in zip(axes, panels):
        m = np.real(np.asarray(m))
        lim = np.max(np.abs(m)) or 1.0
        ax.imshow(m, cmap="coolwarm", vmin=-lim, vmax=lim)
        for (i, j), val in np.ndenumerate(m):
            ax.text(j, i, f"{val:.3g}", ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(cols)), cols, fontsize=7)
        ax.set_yticks(range(len(rows)), rows, fontsize=7)
        ax.set_title(label, fontsize=8)
        ax.grid(False)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def sensitivity_plot(rows, xlabel, ylabel, title, mark=None):
    """A parameter sweep: rows = [(x, y)], the assumed value marked."""
    x, y = np.array(rows).T
    fig, ax = plt.subplots(figsize=(4.6, 2.8))
    ax.semilogx(x, y, "o-")
    if mark is not None:
        ax.axvline(mark, color="C3", ls=":", label="assumed value")
        ax.legend(fontsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def noise_plot(data, labels, top=5):
    """Output noise density of p_hat with the largest contributors, and the rate band."""
    fig, ax = plt.subplots(figsize=(7.0, 3.4))
    w = 2 * np.pi * data["f"]
    ax.loglog(w, data["density"], color="k", lw=1.8, label="total")
    raw = data["raw"]
    from .noise import group_of
    ranked = sorted(((k, v) for k, v in raw.items() if k.startswith("onoise_") and k != "onoise_spectrum"
                     and not k.endswith(("_1overf", "_thermal"))), key=lambda kv: -np.max(kv[1]))
    for key, vec in ranked[:top]:
        ax.loglog(w, vec, lw=0.9, label=group_of(key[len("onoise_"):], labels))
    lo, hi = (2 * np.pi * f for f in data["band_hz"])
    ax.axvspan(lo, hi, color="C2", alpha=0.08, label="rate band")
    ax.set_xlabel("angular frequency (rad/s)")
    ax.set_ylabel("p_hat noise (V/rtHz)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    return fig


def tolerance_histograms(result, nominal):
    """Distributions of wL, wH, wo and of the common-mode leak into p_hat."""
    fig, axes = plt.subplots(1, 4, figsize=(10, 2.6))
    for ax, key, unit in zip(axes, ("wL", "wH", "wo", "cm_into_p"), ("rad/s", "rad/s", "rad/s", "")):
        ax.hist(result[key], bins=40, color="C0", alpha=0.8)
        if key in nominal:
            ax.axvline(nominal[key], color="C3", ls=":", label="nominal")
        ax.set_title(f"{key} {unit}", fontsize=8)
        ax.grid(False)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return fig
