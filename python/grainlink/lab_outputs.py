"""Writing the lab's results: doublet tests, envelopes, calibrations. Every
file is written atomically."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from grainlink import plots
from grainlink._core import __version__
from grainlink.io import atomic_write_text, save_figure, write_csv, write_json
from grainlink.lab import DoubletResult, evaluate_criterion
from grainlink.materials import BondMaterial


def write_doublet(result: DoubletResult, material: BondMaterial, out: str | Path) -> dict[str, Path]:
    """``curve.csv``, ``summary.json`` (slope, threshold in SI; threshold null
    when it did not break) and ``curve.png``."""
    out = Path(out)
    unit_slope, unit_load = ("N·m/rad", "N·m") if result.mode == "torque" else ("N/m", "N")
    files = {
        "curve": write_csv(out / "curve.csv", list(result.columns), zip(result.displacement.tolist(), result.force.tolist())),
        "summary": write_json(out / "summary.json", {
            "grainlink_version": __version__,
            "mode": result.mode,
            "slope": result.slope,
            "threshold": result.threshold,
            "broken": result.broken,
            "slope_unit": unit_slope,
            "threshold_unit": unit_load,
            "dissipated_J": result.dissipated,
            "material": material.to_dict(),
        }),
    }
    fig = plots.doublet_figure(result, f"doublet in {result.mode} ({material.bond_law.type})")
    files["plot"] = save_figure(fig, out / "curve.png")
    plots.plt.close(fig)
    return files


def write_envelope(points: np.ndarray, labels: list[str], material: BondMaterial, out: str | Path) -> dict[str, Any]:
    """``points.csv`` (fn_N,ft_N,m_Nm), ``summary.json`` (largest relative
    distance of a point from the analytic surface: |s − 1|, s the load factor
    that brings it onto the surface along its ray from the origin) and
    ``envelope.png``."""
    out = Path(out)
    ev = evaluate_criterion(material.criterion, points)
    distance = np.abs(ev[:, 4] - 1.0)
    summary = {
        "grainlink_version": __version__,
        "criterion": material.criterion.to_dict(),
        "points": int(len(points)),
        "max_relative_distance": float(distance.max()) if len(points) else None,
        "mean_relative_distance": float(distance.mean()) if len(points) else None,
        "distance_definition": "|s - 1|, s the load factor: the rupture loads divided by s lie on the criterion's surface",
    }
    files = {
        "points": write_csv(out / "points.csv", ["fn_N", "ft_N", "m_Nm", "section"],
                            ([*map(float, p), lab] for p, lab in zip(points, labels))),
        "summary": write_json(out / "summary.json", summary),
    }
    fig = plots.envelope_figure(points, labels, lambda l: evaluate_criterion(material.criterion, l)[:, 3],
                                material.criterion.type)
    files["plot"] = save_figure(fig, out / "envelope.png")
    plots.plt.close(fig)
    return {"files": files, "summary": summary}


def write_calibration(material: BondMaterial, table: dict[str, Any], fits: dict[str, Any], out: str | Path, source: str) -> dict[str, Path]:
    """``material.toml``, ``calibration.json``, and ``report.md`` with one
    figure per test type (each trial's curve and fit)."""
    from grainlink.calibration import COLUMNS

    out = Path(out)
    files = {
        "material": material.save(out / "material.toml", header=f"grainlink material calibrated from {source}"),
        "calibration": write_json(out / "calibration.json", table),
    }
    md = [f"# Calibration from {source}", "",
          "| test | stiffness | std | threshold | std | trials | broken | skipped |", "|---|---|---|---|---|---|---|---|"]
    for test, row in table.items():
        unit = ("N·m/rad", "N·m") if test == "torque" else ("N/m", "N")
        th = "—" if row["threshold"] is None else f"{row['threshold']:.5g} {unit[1]}"
        ths = "—" if row["threshold_std"] is None else f"{row['threshold_std']:.3g}"
        md.append(f"| {test} | {row['stiffness']:.5g} {unit[0]} | {row['stiffness_std']:.3g} | {th} | {ths} | "
                  f"{row['trials']} | {row['broken_trials']} | {len(row['skipped'])} |")
    md += ["", "Slope: Theil–Sen fit of the loading branch between 20% and 80% of the peak. Threshold: peak of the "
           "curve (running median of 3) when the trial broke.", ""]
    for test, fit in fits.items():
        fig = plots.calibration_figure(fit, COLUMNS[test])
        files[test] = save_figure(fig, out / f"{test}.png")
        plots.plt.close(fig)
        md += [f"## {test}", "", f"![{test}]({test}.png)", ""]
        for p, reason in fit.skipped:
            md.append(f"- skipped `{p.name}`: {reason}")
        md += ["| trial | slope | threshold |", "|---|---|---|"]
        md += [f"| {t.path.name} | {t.slope:.5g} | {'—' if t.threshold is None else f'{t.threshold:.5g}'} |" for t in fit.trials]
        md.append("")
    files["report"] = atomic_write_text(out / "report.md", "\n".join(md) + "\n")
    return files
