"""Plots. They read arrays (from result files or results), never a live simulation."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from numpy.typing import ArrayLike  # noqa: E402

if TYPE_CHECKING:
    from grainlink.calibration import TestFit
    from grainlink.lab import DoubletResult

__all__ = ["plt", "TERM_COLOURS", "TERM_NAMES", "force_displacement_figure", "dominant_term", "draw_sample", "fracture_figure",
           "curves_figure", "doublet_figure", "envelope_figure", "calibration_figure"]


def force_displacement_figure(displacement: ArrayLike, force: ArrayLike, broken_bonds: ArrayLike | None = None,
                              summary: dict[str, Any] | None = None, title: str = "") -> Figure:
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


#: Colour of a broken bond by the term of ζ that dominated its rupture.
TERM_COLOURS = {"traction": "tab:red", "shear": "tab:blue", "moment": "tab:green"}
TERM_NAMES = ("traction", "shear", "moment")


def dominant_term(terms: ArrayLike) -> str:
    """Which term of the criterion was the largest at rupture: the normal
    (traction), the tangential (shear) or the moment term."""
    return TERM_NAMES[int(np.argmax(np.asarray(terms)))]


#: A broken bond as drawn: (x m, y m, dominant term).
BrokenMark = tuple[float, float, str]


def draw_sample(ax: Axes, positions: ArrayLike, radii: np.ndarray, bond_rows: np.ndarray, intact: np.ndarray, labels: np.ndarray | None = None,
                broken: Sequence[BrokenMark] | None = None, platens_y: Sequence[float] | None = None,
                core_hull: np.ndarray | None = None, numbers: Sequence[int] | np.ndarray | None = None,
                ) -> tuple[PatchCollection, LineCollection, list[Line2D]]:
    """Draws grains as discs (coloured by fragment label), intact bonds as
    lines between centres, broken bonds as crosses at their rupture point
    coloured by dominant term (``broken``: list of (x, y, term)), platens as
    thick lines. Returns the artists, for animation."""
    from matplotlib.patches import Circle

    positions = np.asarray(positions)
    cmap = plt.get_cmap("tab20")
    if labels is None:
        labels = np.zeros(len(positions), dtype=int)
    colours = [cmap(int(l) % 20) for l in labels]
    discs = PatchCollection([Circle(p, r) for p, r in zip(positions, radii)], facecolors=colours, edgecolors="k", linewidths=0.6, alpha=0.85)
    ax.add_collection(discs)
    segs = [positions[[i, j]] for (i, j), ok in zip(bond_rows, intact) if ok]
    lines = LineCollection(segs, colors="k", linewidths=1.4)
    ax.add_collection(lines)
    marks = []
    for term in TERM_NAMES:
        pts = np.array([(x, y) for x, y, t in (broken or []) if t == term]).reshape(-1, 2)
        (m,) = ax.plot(pts[:, 0], pts[:, 1], "x", color=TERM_COLOURS[term], ms=7, mew=2, label=f"broken: {term}")
        marks.append(m)
    if numbers is not None:
        for p, n in zip(positions, numbers):
            ax.text(p[0], p[1], str(n), ha="center", va="center", fontsize=6)
    pad = 1.5 * float(np.max(radii))
    lo, hi = positions.min(axis=0) - pad, positions.max(axis=0) + pad
    if platens_y is not None:
        for y in platens_y:
            ax.plot([lo[0], hi[0]], [y, y], color="0.3", lw=4, solid_capstyle="butt")
    if core_hull is not None and len(core_hull) >= 3:
        h = np.vstack([core_hull, core_hull[:1]])
        ax.plot(h[:, 0], h[:, 1], "--", color="tab:purple", lw=1.5, label="core hull")
    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1] - pad * 0.3, hi[1] + pad * 0.3)
    ax.set_xticks([])
    ax.set_yticks([])
    return discs, lines, marks


def fracture_figure(positions: ArrayLike, radii: np.ndarray, bond_rows: np.ndarray, intact: np.ndarray, labels: np.ndarray | None,
                    broken: Sequence[BrokenMark] | None, platens_y: Sequence[float] | None, core_hull: np.ndarray | None,
                    numbers: Sequence[int] | np.ndarray | None, title: str = "") -> Figure:
    """The sample at the end of a test: fragments by colour, intact bonds,
    broken bonds by dominant term, the core's hull."""
    fig, ax = plt.subplots(figsize=(6, 5.5))
    draw_sample(ax, positions, radii, bond_rows, intact, labels, broken, platens_y, core_hull, numbers)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.01), ncol=4, fontsize=8, frameon=False)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def curves_figure(curves: dict[str, Any], title: str = "") -> Figure:
    """Overlay of force–displacement curves: {name: (displacement m, force N)}."""
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for name, (d, f) in curves.items():
        ax.plot(np.asarray(d) * 1e3, np.asarray(f) * 1e-3, lw=1.5, label=name)
    ax.set_xlabel("upper platen travel (mm)")
    ax.set_ylabel("force on the upper platen (kN)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=9)
    ax.set_title(title)
    fig.tight_layout()
    return fig


def doublet_figure(result: DoubletResult, title: str = "") -> Figure:
    """A doublet test's curve with its fitted slope and threshold."""
    x, y = np.asarray(result.displacement), np.asarray(result.force)
    torque = result.mode == "torque"
    xs, ys = (x * 1e3, y) if torque else (x * 1e6, y)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.plot(xs, ys, color="tab:blue", lw=1.8, label=result.mode)
    if np.isfinite(result.slope):
        top = result.threshold if result.threshold is not None else y.max()
        u = np.array([0.0, top / result.slope])
        ax.plot(u * (1e3 if torque else 1e6), result.slope * u, "--", color="gray", lw=1,
                label=f"slope {result.slope:.4g} {'N·m/rad' if torque else 'N/m'}")
    if result.threshold is not None:
        ax.axhline(result.threshold, color="tab:red", lw=0.8, ls=":",
                   label=f"threshold {result.threshold:.4g} {'N·m' if torque else 'N'}")
    ax.set_xlabel("relative rotation γ (mrad)" if torque else
                  {"traction": "opening d_n (µm)", "compression": "closing −d_n (µm)", "shear": "sliding d_t (µm)"}[result.mode])
    ax.set_ylabel("moment (N·m)" if torque else "force (N)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or f"doublet in {result.mode}")
    fig.tight_layout()
    return fig


def envelope_figure(points: np.ndarray, labels: Sequence[str], zeta_on_grid: Callable[[np.ndarray], np.ndarray], criterion_name: str) -> Figure:
    """The three sections of the rupture surface: the rupture points of the
    section paths over the criterion's ζ = 0 line. ``zeta_on_grid(loads)``
    returns ζ for (K, 3) loads."""
    points = np.asarray(points)
    label_of = np.asarray(labels)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4))
    spec = [("ft_fn", 0, 1, "f_n (N)", "f_t (N)", "f_t – f_n at M = 0"),
            ("m_fn", 0, 2, "f_n (N)", "M (N·m)", "M – f_n at f_t = 0"),
            ("ft_m", 2, 1, "M (N·m)", "f_t (N)", "f_t – M at f_n = 0")]
    for ax, (lab, a, b, xl, yl, title) in zip(axes, spec):
        sel = label_of == lab
        pa, pb = points[sel, a], points[sel, b]
        span_a = max(np.abs(pa).max() if sel.any() else 1.0, 1e-12)
        span_b = max(np.abs(pb).max() if sel.any() else 1.0, 1e-12)
        lo_a, hi_a = (pa.min(), pa.max()) if sel.any() else (-1.0, 1.0)
        lo_b, hi_b = (pb.min(), pb.max()) if sel.any() else (-1.0, 1.0)
        ga, gb = np.meshgrid(np.linspace(lo_a - 0.2 * span_a, hi_a + 0.2 * span_a, 301),
                             np.linspace(lo_b - 0.2 * span_b, hi_b + 0.2 * span_b, 301))
        loads = np.zeros((ga.size, 3))
        loads[:, a] = ga.ravel()
        loads[:, b] = gb.ravel()
        z = zeta_on_grid(loads).reshape(ga.shape)
        ax.contour(ga, gb, z, levels=[0.0], colors="k", linewidths=1.2)
        ax.plot(pa, pb, "o", ms=4, color="tab:red", label="rupture on a proportional path")
        ax.plot([], [], "k-", label=f"{criterion_name}: ζ = 0")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.axhline(0, color="0.6", lw=0.5)
        ax.axvline(0, color="0.6", lw=0.5)
    axes[0].legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return fig


def calibration_figure(fit: TestFit, units: tuple[str, str]) -> Figure:
    """Each trial's curve and its fitted loading line, for one test type."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    cmap = plt.get_cmap("tab10")
    for n, t in enumerate(fit.trials):
        c = cmap(n % 10)
        ax.plot(t.x, t.y, color=c, lw=0.8, alpha=0.8)
        u = np.array(t.fit_range)
        ax.plot(u, t.intercept + t.slope * u, color=c, lw=2.2, alpha=0.9)
        if t.threshold is not None:
            ax.plot(t.x[np.argmax(t.y)], t.threshold, "v", color=c, ms=5)
    ax.set_xlabel(units[0])
    ax.set_ylabel(units[1])
    ax.grid(alpha=0.3)
    ax.set_title(f"{fit.test}: {len(fit.trials)} trials (thin: measured; thick: fitted loading branch; ▼ threshold)", fontsize=9)
    fig.tight_layout()
    return fig
