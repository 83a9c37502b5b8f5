"""Strength scatter of a 10 × 10 bonded hexagonal lattice of the paper's discs
with Weibull bond strengths: 20 seeds for each of two moduli, each specimen compressed between
platens until ruin (grainlink.compression with the paper's settings, a platen
speed of 0.01 m/s); the histogram of the peak forces and their statistics.

    python validation/dispersion_scatter.py [--seeds 20] [--moduli 3 10] [--out docs/figures/dispersion_peaks.png]

Prints a markdown table (docs/material-tests.md, Bond dispersion, holds its output) and writes the figure."""

from __future__ import annotations

import argparse
import time

import numpy as np

from grainlink import dispersion
from grainlink.compression import CompressionSettings, compress
from grainlink.io import save_figure
from grainlink.sample import Sample
from grainlink.samples import hexagonal_lattice

SETTINGS: dict = {}  # the paper's settings (grainlink.compression.CompressionSettings)


def peak_force(strength_factors=None) -> float:
    s = hexagonal_lattice(10, 10)
    s = Sample(s.positions, s.radii, s.ids, s.bonds, strength_factors=strength_factors)
    return compress(s, CompressionSettings(**SETTINGS)).summary["peak_force_N"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--moduli", type=float, nargs="+", default=[3.0, 10.0])
    ap.add_argument("--out", default="docs/figures/dispersion_peaks.png")
    a = ap.parse_args()
    started = time.perf_counter()
    m_bonds = len(hexagonal_lattice(10, 10).bonds)
    uniform = peak_force()
    peaks = {}
    for m in a.moduli:
        law = dispersion.Distribution(distribution="weibull", modulus=m)
        peaks[m] = np.array([peak_force(dispersion.draw_factors(law, m_bonds, seed)) for seed in range(a.seeds)])
    print(f"uniform bonds: peak force {uniform:.0f} N\n")
    print("| Weibull modulus m | bond strength cv | mean peak (N) | std (N) | cv of the peak | min (N) | max (N) |")
    print("|---|---|---|---|---|---|---|")
    for m, f in peaks.items():
        g1, g2 = dispersion.weibull_mean(m), dispersion.weibull_mean(m / 2)
        bond_cv = np.sqrt(g2 / g1**2 - 1)
        print(f"| {m:g} | {bond_cv:.3f} | {f.mean():.0f} | {f.std():.0f} | {f.std() / f.mean():.3f} | {f.min():.0f} | {f.max():.0f} |")
    print(f"\n{a.seeds} seeds × {len(a.moduli)} moduli in {time.perf_counter() - started:.0f} s")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    every = np.concatenate(list(peaks.values()))
    bins = np.linspace(every.min(), every.max(), 16)
    for m, f in peaks.items():
        ax.hist(f, bins=bins, alpha=0.55, label=f"m = {m:g}: cv {f.std() / f.mean():.2f}")
    ax.axvline(uniform, color="k", ls="--", lw=1, label=f"uniform bonds, {uniform:.0f} N")
    ax.set_xlabel("peak platen force (N)")
    ax.set_ylabel(f"specimens (of {a.seeds})")
    ax.set_title("10 × 10 bonded lattice, Weibull bond strengths (mean factor 1)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, a.out)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
