"""The paper's question (issue 19; MODEL.md §3, §7): the paper's simulated
sample breaks below its measured ones and the paper blames the brittle bond
law. Does the softening law's fracture energy close such a gap, with the
bond strengths held at the doublets' measured thresholds (MODEL.md §4)?

The paper's measured sample curve is not available (only its description),
so this script answers what can be answered honestly:

(a) a sweep of bond_law.fracture_energy G_f on the paper's intact 33-disc
    sample (examples/delenne2002_intact.toml, platen friction 0.3 as the
    reproduction uses): its peak against G_f, the G_f at which the peak is
    10%, 20% or 30% above the brittle one, and what a doublet test would show
    at that G_f (the traction branch falls to zero at d_f = 2 G_f / f^rupt);
(b) `grainlink fit` of G_f alone (strengths fixed) to a STAND-IN measured
    curve, not the paper's data: the brittle model itself with all three
    thresholds raised by 20% (a sample whose bonds are stronger than the
    doublets'), 2% noise. Its peak is above the brittle one by the amount
    the stand-in states; the question is whether ductility reproduces that
    curve or only its peak.

    python validation/fit_fracture_energy.py OUT [--figure]

writes OUT/sweep.csv, OUT/summary.json, OUT/fit/ and OUT/fit_peak/ (the fits'
folders: over the whole curve and up to its peak), and with --figure
docs/calibration/fracture_energy.png. Run again on the same OUT it reads the
runs back (about 74 runs of 1.5–3 s the first time)."""

from __future__ import annotations

import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from grainlink.fit import Fit
from grainlink.fit_runs import ScenarioEvaluator

ROOT = Path(__file__).resolve().parents[1]
INTACT = ROOT / "examples" / "delenne2002_intact.toml"
#: The doublets' measured thresholds and the traction stiffness (MODEL.md §3, §4).
TENSILE, SHEAR, MOMENT, K_TRACTION, K_SHEAR = 1500.0, 900.0, 2.9, 10.8e6, 4.2e6
#: G_f swept (J). The softening law is ductile in a mode only where G_f exceeds that mode's elastic
#: energy at the onset (0.104 J traction, 0.096 J shear, 0.042 J torque): 0.04 J is the brittle law.
SWEEP = [0.04, 0.11, 0.12, 0.14, 0.17, 0.2, 0.25, 0.3, 0.4, 0.5, 0.7, 1.0]
#: The stand-in: the brittle model with every threshold × STRONGER.
STRONGER = 1.2
GAPS = (0.1, 0.2, 0.3)


def base_files(out: Path) -> tuple[Path, Path]:
    """The intact sample as brittle.toml and soft.toml (softening law), without VTK."""
    text = INTACT.read_text().replace("snapshots = 5000             # steps between VTK snapshots", "vtk = false")
    brittle, soft = out / "brittle.toml", out / "soft.toml"
    brittle.write_text(text)
    soft.write_text(text.replace('type = "linear_elastic_brittle"', 'type = "linear_softening"\nfracture_energy = 0.5'))
    return brittle, soft


def curve(r) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(r.curves["platen1_displacement_m"]), np.asarray(r.curves["platen1_force_N"])


def doublet_travel(g_f: float, strength: float, stiffness: float) -> float:
    """Displacement at which a doublet's force is back to zero on a
    proportional path (m): the softening triangle's area f d_f / 2 is G_f,
    d_f = 2 G_f / f; below the onset's elastic energy f²/2k the bond breaks
    at the onset, d_f = f / k (the brittle law)."""
    return max(2.0 * g_f / strength, strength / stiffness)


def main(out: Path, figure: bool) -> None:
    out.mkdir(parents=True, exist_ok=True)
    brittle, soft = base_files(out)
    t0 = time.perf_counter()
    ev_b = ScenarioEvaluator(brittle, workers=2)
    ev_b.open(out / "brittle_runs")
    stronger = {"criterion.tensile_strength": STRONGER * TENSILE, "criterion.shear_strength": STRONGER * SHEAR,
                "criterion.moment_strength": STRONGER * MOMENT}
    rb, rs = ev_b.evaluate([{}, stronger])
    ev_b.close()
    ev = ScenarioEvaluator(soft, workers=2)
    ev.open(out / "sweep_runs")
    sweep = ev.evaluate([{"bond_law.fracture_energy": g} for g in SWEEP])
    ev.close()
    print(f"brittle + stand-in + {len(SWEEP)} softening runs: {time.perf_counter() - t0:.1f} s wall")
    peak_b = float(np.max(curve(rb)[1]))
    peaks = np.array([float(np.max(curve(r)[1])) for r in sweep])
    rows = ["fracture_energy_J,peak_force_N,peak_over_brittle,travel_at_peak_m,doublet_traction_zero_force_m,"
            "doublet_shear_zero_force_m"]
    for g, r, p in zip(SWEEP, sweep, peaks):
        x, y = curve(r)
        rows.append(f"{g},{float(p)!r},{float(p / peak_b)!r},{float(x[int(np.argmax(y))])!r},{doublet_travel(g, TENSILE, K_TRACTION)!r},"
                    f"{doublet_travel(g, SHEAR, K_SHEAR)!r}")
    (out / "sweep.csv").write_text("\n".join(rows) + "\n")
    print(f"brittle peak {peak_b:.0f} N; stand-in (thresholds ×{STRONGER}) peak {np.max(curve(rs)[1]):.0f} N")
    for g, p in zip(SWEEP, peaks):
        print(f"  G_f {g:5.2f} J: peak {p:8.0f} N ({p / peak_b - 1:+.1%}), doublet traction to zero force at "
              f"{doublet_travel(g, TENSILE, K_TRACTION) * 1e6:.0f} µm (brittle: {TENSILE / K_TRACTION * 1e6:.0f} µm)")
    gap_gf = {}
    for gap in GAPS:
        # The first crossing of the peak ratio (linear between the swept G_f).
        ratio = peaks / peak_b - 1
        k = int(np.flatnonzero(ratio >= gap)[0]) if np.any(ratio >= gap) else None  # SWEEP[0] is the brittle law
        if k is None or k == 0:
            gap_gf[gap] = None
            continue
        g = SWEEP[k - 1] + (gap - ratio[k - 1]) * (SWEEP[k] - SWEEP[k - 1]) / (ratio[k] - ratio[k - 1])
        gap_gf[gap] = g
        print(f"  peak +{gap:.0%} at G_f ≈ {g:.3f} J: a doublet in traction would fall from 1500 N to zero over "
              f"{(doublet_travel(g, TENSILE, K_TRACTION) - TENSILE / K_TRACTION) * 1e6:.0f} µm past its peak "
              f"(at {TENSILE / K_TRACTION * 1e6:.0f} µm); in shear from 900 N over "
              f"{(doublet_travel(g, SHEAR, K_SHEAR) - SHEAR / K_SHEAR) * 1e6:.0f} µm (at {SHEAR / K_SHEAR * 1e6:.0f} µm)")

    # (b) the fit of G_f to the stand-in curve, 2% noise.
    x, y = curve(rs)
    y_meas = y + 0.02 * np.max(y) * np.random.default_rng(7).standard_normal(len(y))
    (out / "standin.csv").write_text("displacement_m,force_N\n" + "".join(f"{float(a)!r},{float(b)!r}\n"
                                                                          for a, b in zip(x, y_meas)))
    fits = {}
    for until, folder in (("all", "fit"), ("peak", "fit_peak")):
        spec = {"fit": {"base": "soft.toml", "budget": 60, "seed": 1, "per_iteration": 12,
                        "measured": [{"curve": "standin.csv", "x": "displacement_m", "y": "force_N", "noise": 0.02,
                                      "simulated_x": "platen1_displacement_m", "simulated_y": "platen1_force_N",
                                      "until": until}]},
                "parameters": {"bond_law.fracture_energy": {"prior": "loguniform", "bounds": [0.105, 1.0]}}}
        t0 = time.perf_counter()
        Fit.from_dict(spec, out).run(out / folder, workers=2)  # the same command again: read back, not rerun
        info = json.loads((out / folder / "fit.json").read_text())
        p = info["parameters"]["bond_law.fracture_energy"]
        print(f"fit of G_f to the stand-in, until = {until}: {info['simulations']} simulations, "
              f"{time.perf_counter() - t0:.0f} s wall; G_f {p['mean']:.3f} ± {p['std']:.3f} J (95% {p['interval_95'][0]:.3f} – "
              f"{p['interval_95'][1]:.3f}), MAP {p['map']:.3f}, best χ²/n {info['best_misfit']:.2f} over "
              f"{info['data_points']} points, notes {info['notes']}")
        fits[until] = {"folder": folder, "fracture_energy": p, "best_misfit": info["best_misfit"],
                       "data_points": info["data_points"], "simulations": info["simulations"], "notes": info["notes"]}
    (out / "summary.json").write_text(json.dumps({"brittle_peak_N": peak_b, "standin_peak_N": float(np.max(y)),
                                                  "sweep": dict(zip(map(str, SWEEP), peaks.tolist())),
                                                  "gap_fracture_energy_J": {str(k): v for k, v in gap_gf.items()},
                                                  "fits": fits}, indent=2))
    if figure:
        plot(out, rb, rs, y_meas, sweep, peaks, peak_b, gap_gf, fits)


def plot(out, rb, rs, y_meas, sweep, peaks, peak_b, gap_gf, fits) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from grainlink.fit_runs import _read_series

    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.6))
    a.plot(SWEEP[1:], peaks[1:] / 1e3, "o-", label="softening law, strengths at the doublets' thresholds")
    a.plot(SWEEP[:1], peaks[:1] / 1e3, "o", color="tab:blue", mfc="none",
           label=f"G_f {SWEEP[0]} J, below every mode's onset energy: {peaks[0] / 1e3:.1f} kN")
    a.axhline(peak_b / 1e3, color="k", lw=1, label=f"brittle law: {peak_b / 1e3:.1f} kN")
    for gap in GAPS:
        a.axhline(peak_b * (1 + gap) / 1e3, color="0.6", ls=":", lw=1)
        if gap_gf[gap] is not None:
            a.plot([gap_gf[gap]], [peak_b * (1 + gap) / 1e3], "rs", ms=5)
            a.annotate(f"+{gap:.0%}: G_f {gap_gf[gap]:.2f} J,\ndoublet to 0 N at {doublet_travel(gap_gf[gap], TENSILE, K_TRACTION) * 1e6:.0f} µm",
                       (gap_gf[gap], peak_b * (1 + gap) / 1e3), textcoords="offset points", xytext=(8, -14), fontsize=7)
    a.set_xscale("log")
    a.axvline(0.104, color="0.8", lw=1)
    a.set_xlabel("fracture energy G_f (J)   [0.104 J: elastic energy at the traction onset]")
    a.set_ylabel("peak force of the intact sample (kN)")
    a.set_title("(a) the sample's peak against the bonds' fracture energy")
    a.legend(fontsize=8, loc="upper left")
    xb, yb = curve(rb)
    xs, ys = curve(rs)
    b.plot(xb * 1e3, yb / 1e3, "k-", lw=1, label="brittle law (doublet thresholds)")
    b.plot(xs * 1e3, y_meas / 1e3, ".", color="tab:orange", ms=3,
           label=f"stand-in 'measured': brittle, thresholds ×{STRONGER}, 2% noise")
    import csv

    for until, color in (("all", "tab:blue"), ("peak", "tab:green")):
        f = fits[until]
        rows = list(csv.DictReader(open(out / f["folder"] / "samples.csv")))
        ib = min(range(len(rows)), key=lambda i: float(rows[i]["misfit"]))
        ids = rows[ib]["run_ids"]
        rid = json.loads(ids)[0] if ids.startswith("[") else ids
        c = _read_series(out / f["folder"] / "runs" / rid / "series.csv")
        b.plot(c["platen1_displacement_m"] * 1e3, c["platen1_force_N"] / 1e3, color=color, lw=1.5,
               label=f"softening fitted {'over the whole curve' if until == 'all' else 'up to the peak'}: G_f "
                     f"{f['fracture_energy']['map']:.3f} J (best χ²/n {f['best_misfit']:.1f})")
    b.set_xlabel("platen travel (mm)")
    b.set_ylabel("force (kN)")
    b.set_title("(b) G_f fitted to a stand-in curve (not the paper's data)")
    b.legend(fontsize=7.5, loc="lower right")
    fig.tight_layout()
    d = ROOT / "docs" / "calibration"
    d.mkdir(exist_ok=True)
    fig.savefig(d / "fracture_energy.png", dpi=110)
    shutil.copy(d / "fracture_energy.png", out / "fracture_energy.png")


if __name__ == "__main__":
    main(Path(sys.argv[1]), "--figure" in sys.argv)
