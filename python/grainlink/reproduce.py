"""Reproduction of the paper's validation (Delenne et al. 2002, Figs. 6–9;
MODEL.md §7): the 33-cylinder sample in compression, intact and with one
cylinder removed (12, 13, 18 or 19)."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable

import numpy as np

import grainlink
from grainlink import plots
from grainlink.analysis import core_shape, fragments, static_stiffness
from grainlink.compression import CompressionResult, CompressionSettings, compress
from grainlink.io import save_figure, write_csv, write_json
from grainlink.paper import PAPER  # noqa: F401  (re-exported: grainlink.reproduce.PAPER)
from grainlink.report import write_report
from grainlink.samples import delenne2002

if TYPE_CHECKING:
    from grainlink.sample import Sample
    from grainlink.simulation import Simulation

CASES = {"intact": None, "defect12": 12, "defect13": 13, "defect18": 18, "defect19": 19}

#: Tangential stiffness of the platens' contacts for the no-slip static solve
#: (N/m): 1e5 × the penalty k_n, rigid for the solve (1e10 gives 0.03% less).
NO_SLIP_STIFFNESS = 1e13

#: Quasi-static bound: from 10% of the peak force to the first rupture, the
#: kinetic energy stays below 0.1% of the elastic energy. What kinetic energy
#: there is then is that of the grains following the platen at its steady
#: velocity (∝ v²); a dynamic response (waves, rattling, inertia resisting the
#: load) would put it at 1% and more. Measured: 1.7e-4 at 0.01 m/s, falling
#: as v² at lower speeds.
KINETIC_TO_ELASTIC_BOUND = 1e-3

#: A grain touches a platen when its gap to it is below this fraction of its radius.
PLATEN_TOUCH = 0.02


@dataclasses.dataclass
class Case:
    name: str
    defect: int | None
    result: CompressionResult
    summary: dict[str, Any]
    files: dict[str, Any]


def _bond_rows(sim: Simulation) -> np.ndarray:
    row = {int(g): k for k, g in enumerate(sim.ids)}
    return np.array([(row[int(a)], row[int(b)]) for a, b in sim.bond_grains], dtype=int).reshape(-1, 2)


def analyse(sample: Sample, result: CompressionResult) -> dict[str, Any]:
    """Fragments, the core and its shape, the quasi-static ratio, the static stiffness."""
    sim = result.simulation
    assert sim is not None  # compress() keeps its simulation in the result
    rows = _bond_rows(sim)
    intact = sim.bond_intact
    labels = fragments(len(sample), rows, intact)
    pos, rad = sim.positions, sim.radii
    low, high = sim.platen_points[0, 1], sim.platen_points[1, 1]
    touching = (pos[:, 1] - rad - low < PLATEN_TOUCH * rad) | (high - pos[:, 1] - rad < PLATEN_TOUCH * rad)
    sizes = np.bincount(labels)
    candidates = np.unique(labels[touching])
    core = int(candidates[np.argmax(sizes[candidates])]) if len(candidates) else int(np.argmax(sizes))
    members = np.flatnonzero(labels == core)
    # The shape test reads the core's grains in the reference state: the
    # core is intact, so its shape is that of its reference lattice.
    shape = core_shape(sample.positions[members])
    inside = np.isin(rows, members).all(axis=1)
    f = result.force
    ip = int(np.argmax(f))
    first = int(np.argmax(result.broken_bonds > 0)) if result.broken_bonds[-1] > 0 else len(f)
    pre = (np.arange(len(f)) < first) & (f >= 0.1 * f[ip])
    return {
        "fragments": int(labels.max() + 1),
        "fragment_sizes": sorted((int(s) for s in sizes), reverse=True),
        "core_grains": [int(g) for g in sim.ids[members]],
        "core_is_triangular": shape["is_triangular"],
        "core_hull_corners": shape["hull_corners"],
        "core_triangle_fill": shape["triangle_fill"],
        "core_hull_m": shape["hull"],
        "core_bonds_intact": int((inside & intact).sum()),
        "core_bonds_broken": int((inside & ~intact).sum()),
        "kinetic_to_elastic_max_before_rupture": float(result.kinetic_to_elastic[pre].max()) if pre.any() else None,
        "static_stiffness_N_per_m": static_stiffness(sample),
        "static_stiffness_no_slip_N_per_m": static_stiffness(sample, platen_tangential_stiffness=NO_SLIP_STIFFNESS),
        "_labels": labels,
        "_rows": rows,
    }


def write_case(out: Path, name: str, sample: Sample, result: CompressionResult, a: dict[str, Any], movie: bool = True) -> dict[str, Path]:
    """Writes a case's curve, events, plots and movie into ``out``."""
    sim = result.simulation
    assert sim is not None  # compress() keeps its simulation in the result
    files: dict[str, Path] = {}
    files["curve"] = write_csv(out / "curve.csv", ["displacement_m", "force_N", "broken_bonds", "kinetic_to_elastic"],
                               zip(result.displacement.tolist(), result.force.tolist(), result.broken_bonds.tolist(),
                                   result.kinetic_to_elastic.tolist()))
    files["events"] = write_csv(
        out / "events.csv",
        ["time_s", "step", "bond_id", "grain_i", "grain_j", "x_m", "y_m", "normal_force_N", "tangential_force_N",
         "moment_Nm", "term_normal", "term_tangential", "term_moment", "zeta", "energy_J", "dominant"],
        ([e.time, e.step, e.bond_id, e.grain_i, e.grain_j, e.position[0], e.position[1], e.normal_force,
          e.tangential_force, e.moment, *e.terms, e.zeta, e.energy, plots.dominant_term(e.terms)] for e in result.events),
    )
    fig = plots.force_displacement_figure(result.displacement, result.force, result.broken_bonds, result.summary, name)
    files["curve_plot"] = save_figure(fig, out / "curve.png")
    plots.plt.close(fig)
    broken = [(e.position[0], e.position[1], plots.dominant_term(e.terms)) for e in result.events]
    platens_y = (sim.platen_points[0, 1], sim.platen_points[1, 1])
    core_hull = np.array(a["core_hull_m"]) if a["core_hull_corners"] >= 3 else None
    if core_hull is not None:
        # Drawn on the deformed sample: move the reference hull with the core's mean displacement.
        members = np.isin(sim.ids, a["core_grains"])
        core_hull = core_hull + (sim.positions[members] - sample.positions[members]).mean(axis=0)
    title = f"{name}: {a['fragments']} fragments, core of {len(a['core_grains'])} grains" + (
        " (triangular)" if a["core_is_triangular"] else "")
    fig = plots.fracture_figure(sim.positions, sim.radii, a["_rows"], sim.bond_intact, a["_labels"], broken, platens_y,
                                core_hull, sim.ids, title)
    files["fracture"] = save_figure(fig, out / "fracture.png")
    plots.plt.close(fig)
    if movie:
        from grainlink.movies import write_movie

        files["movie"] = write_movie(out / "movie", result.snapshots, sim.radii, a["_rows"], sim.bond_ids, result.events,
                                     (result.displacement, result.force), name)
    return files


def run(out: str | Path, settings: CompressionSettings | None = None, cases: Iterable[str] | None = None, movies: bool = True,
        checks: bool = True, progress: Callable[[str, float, float, int], None] | None = None,
        log: Callable[[str], None] = print) -> dict[str, Any]:
    """Runs the cases, the quasi-static checks, and writes every output under ``out``."""
    out = Path(out)
    base = settings or CompressionSettings()
    base = dataclasses.replace(base, snapshot_travel=base.snapshot_travel or 2e-6)
    names = list(CASES) if cases is None else list(cases)
    started = time.perf_counter()
    summary: dict[str, Any] = {"grainlink_version": grainlink.__version__, "cases": {}, "checks": {}}
    curves = {}
    case_files = {}
    for name in names:
        defect = CASES[name]
        sample = delenne2002(defect)
        cb = None if progress is None else (lambda d, f, b, name=name: progress(name, d, f, b))
        try:
            result = compress(sample, base, progress=cb)
        except grainlink.SimulationError as e:
            # The cases so far stay written; the summary says where it stopped.
            summary.update(status="diverged", error=f"{name}: {e}", wall_time_s=time.perf_counter() - started)
            write_json(out / "summary.json", summary)
            raise
        a = analyse(sample, result)
        files = write_case(out / name, name, sample, result, a, movie=movies)
        case_files[name] = files
        s = {k: v for k, v in result.summary.items() if k != "settings"}
        s.update({k: v for k, v in a.items() if not k.startswith("_")})
        s["defect"] = defect
        summary["cases"][name] = s
        summary.setdefault("settings", result.summary["settings"])
        curves[name] = (result.displacement, result.force)
        log(f"{name:9s} peak {s['peak_force_N'] / 1e3:7.2f} kN at {s['displacement_at_peak_m'] * 1e3:.4f} mm, "
            f"stiffness {s['stiffness_N_per_m'] / 1e6:6.2f} N/µm (static solves {s['static_stiffness_N_per_m'] / 1e6:6.2f}–{s['static_stiffness_no_slip_N_per_m'] / 1e6:.2f}), "
            f"{s['broken_bonds']:2d} broken, {s['fragments']} fragments, core {len(s['core_grains'])} grains"
            f"{' triangular' if s['core_is_triangular'] else ''}")
    if checks and "intact" in summary["cases"]:
        summary["checks"] = quasi_static_checks(summary["cases"]["intact"], base, log)
    fig = plots.curves_figure(curves, "Delenne et al. (2002) samples in compression")
    save_figure(fig, out / "curves.png")
    plots.plt.close(fig)
    summary["wall_time_s"] = time.perf_counter() - started
    summary["status"] = "finished"
    write_json(out / "summary.json", summary)
    write_report(out, summary, case_files)
    return summary


def quasi_static_checks(intact: dict[str, Any], base: CompressionSettings, log: Callable[[str], None]) -> dict[str, Any]:
    """Halving the loading velocity, halving dt, the kinetic-to-elastic bound."""
    checks = {}
    ref_peak, ref_k = intact["peak_force_N"], intact["stiffness_N_per_m"]
    plain = dataclasses.replace(base, snapshot_travel=None)
    for label, settings, peak_tol, k_tol in (
        ("half_speed", dataclasses.replace(plain, speed=plain.speed / 2), 0.02, 0.01),
        ("half_dt", dataclasses.replace(plain, dt_fraction=plain.dt_fraction / 2), 0.01, 0.01),
    ):
        r = compress(delenne2002(), settings).summary
        dp = abs(r["peak_force_N"] / ref_peak - 1)
        dk = abs(r["stiffness_N_per_m"] / ref_k - 1)
        checks[label] = {"peak_force_N": r["peak_force_N"], "stiffness_N_per_m": r["stiffness_N_per_m"],
                         "peak_change": dp, "stiffness_change": dk, "peak_tolerance": peak_tol,
                         "stiffness_tolerance": k_tol, "passed": bool(dp < peak_tol and dk < k_tol)}
        log(f"check {label:10s}: peak changes by {dp * 100:.3f}% (< {peak_tol * 100:g}%), stiffness by "
            f"{dk * 100:.3f}% (< {k_tol * 100:g}%): {'ok' if checks[label]['passed'] else 'FAILED'}")
    ke = intact["kinetic_to_elastic_max_before_rupture"]
    checks["kinetic_to_elastic"] = {"max_before_rupture": ke, "bound": KINETIC_TO_ELASTIC_BOUND,
                                    "passed": bool(ke is not None and ke < KINETIC_TO_ELASTIC_BOUND)}
    log(f"check kinetic/elastic from 10% of the peak to the first rupture: max {ke:.2e} (< {KINETIC_TO_ELASTIC_BOUND:g}): "
        f"{'ok' if checks['kinetic_to_elastic']['passed'] else 'FAILED'}")
    # Platens that let the grains slide freely and platens that hold them
    # bound the stiffness (Rayleigh: a constraint only stiffens an elastic
    # network); 2% below the lower bound is the geometric softening of the
    # fit window (docs/validation/delenne2002.md).
    free, held = intact["static_stiffness_N_per_m"], intact["static_stiffness_no_slip_N_per_m"]
    inside = (1 - 0.02) * free <= ref_k <= (1 + 0.02) * held
    closer = "no-slip" if abs(ref_k - held) < abs(ref_k - free) else "frictionless"
    checks["static_stiffness"] = {"dynamic_N_per_m": ref_k, "static_frictionless_N_per_m": free,
                                  "static_no_slip_N_per_m": held, "tolerance": 0.02, "closer_to": closer,
                                  "passed": bool(inside)}
    log(f"check stiffness {ref_k / 1e6:.2f} N/µm between the static solves with frictionless ({free / 1e6:.2f}) "
        f"and no-slip ({held / 1e6:.2f}) platens (2% margin), closer to {closer}: "
        f"{'ok' if inside else 'FAILED'}")
    return checks
