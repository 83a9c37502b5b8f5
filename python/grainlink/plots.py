"""Plots. They read arrays (from result files or results), never a live simulation."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def force_displacement_figure(displacement, force, broken_bonds=None, summary=None, title: str = ""):
    """Platen force (kN) against its travel (mm), the peak and the initial
    slope marked, broken bonds on a second axis."""
    d = np.asarray(displacement) * 1e3
    f = np.asarray(force) * 1e-3
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(d, f, color="tab:blue", lw=1.6, label="platen force")
    if summary:
        ip = int(np.argmax(f))
        ax.plot(d[ip], f[ip], "o", color="tab:red", label=f"peak {summary['peak_force_N'] / 1e3:.2f} kN")
        k = summary.get("stiffness_N_per_m")
        if k and np.isfinite(k):
            xs = np.array([0.0, d[ip]])
            ax.plot(xs, k * xs * 1e-3 * 1e-3, "--", color="gray", lw=1, label=f"initial slope {k / 1e6:.1f} kN/mm")
    ax.set_xlabel("upper platen travel (mm)")
    ax.set_ylabel("force on the upper platen (kN)")
    ax.set_ylim(bottom=0, top=max(1e-9, float(np.max(f))) * 1.15)
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    if broken_bonds is not None:
        ax2 = ax.twinx()
        ax2.step(d, np.asarray(broken_bonds), where="post", color="tab:orange", lw=1, alpha=0.8, label="broken bonds")
        ax2.set_ylabel("broken bonds", color="tab:orange")
        ax2.set_ylim(bottom=0)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8)
    else:
        ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return fig
