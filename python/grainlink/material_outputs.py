"""Writing a material test's results (grainlink.material_tests): curve.csv,
summary.json, events.csv, curve.png, fracture.png and the movie, each
atomically; a biaxial test writes one subfolder per confinement and the
Mohr–Coulomb fit at the top."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Sequence

import numpy as np

from grainlink import plots
from grainlink.analysis import fragments
from grainlink.io import save_figure, write_csv, write_json
from grainlink.material_tests import CURVE_COLUMNS, TestResult

if TYPE_CHECKING:
    from matplotlib.figure import Figure

EVENT_COLUMNS = ["time_s", "step", "bond_id", "grain_i", "grain_j", "x_m", "y_m", "normal_force_N", "tangential_force_N",
                 "moment_Nm", "term_normal", "term_tangential", "term_moment", "zeta", "energy_J", "mode"]

#: Colour of each crack mode (the fracture plot's).
_MODE_COLOURS = plots.TERM_COLOURS


def curve_figure(result: TestResult, title: str = "") -> Figure:
    """Stress against axial strain (and lateral and volumetric strain, and the
    lateral stress where held), the 50%-of-peak tangent marked; cumulated
    cracks by mode on a second panel."""
    c, s = result.curve, result.summary
    fig, (ax, ax_c) = plots.plt.subplots(2, 1, figsize=(7, 6.5), sharex=False, gridspec_kw={"height_ratios": [3, 2]})
    e, sig = c["axial_strain"], c["axial_stress_Pa"] * 1e-6
    ax.plot(e, sig, color="tab:blue", lw=1.6, label="axial stress")
    if np.any(np.isfinite(c["lateral_stress_Pa"])):
        ax.plot(e, c["lateral_stress_Pa"] * 1e-6, color="tab:purple", lw=1.2, label="lateral stress")
    ip = int(np.argmax(sig)) if result.test != "biaxial" else int(np.argmax(sig - np.nan_to_num(c["lateral_stress_Pa"]) * 1e-6))
    ax.plot(e[ip], sig[ip], "o", color="tab:red", label=f"peak {s['peak_stress_Pa'] / 1e6:.4g} MPa")
    E = s.get("youngs_modulus_Pa")
    if E:
        # The tangent through the point where the strength first reaches 50% of its peak.
        q = sig - (np.nan_to_num(c["lateral_stress_Pa"]) * 1e-6 if result.test == "biaxial" else 0.0)
        k = int(np.argmax(q >= 0.5 * q[ip]))
        x = np.array([max(0.0, e[k] - 0.6 * e[ip]), min(e[-1], e[k] + 0.6 * e[ip])])
        ax.plot(x, sig[k] + E * (x - e[k]) * 1e-6, "--", color="gray", lw=1, label=f"E (tangent at 50% of peak) {E / 1e9:.4g} GPa")
    ax.set_xlabel("axial strain")
    ax.set_ylabel("stress (MPa)")
    ax.grid(alpha=0.3)
    axr = ax.twinx()
    axr.plot(e, c["lateral_strain"], color="tab:green", lw=1, alpha=0.8, label="lateral strain")
    axr.plot(e, c["volumetric_strain"], color="tab:olive", lw=1, ls=":", label="volumetric strain")
    axr.set_ylabel("lateral, volumetric strain")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = axr.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="best", fontsize=8)
    ax.set_title(title)
    for mode in plots.TERM_NAMES:
        ax_c.step(e, c[f"cracks_{mode}"], where="post", color=_MODE_COLOURS[mode], label=mode)
    ax_c.set_xlabel("axial strain")
    ax_c.set_ylabel("cumulated cracks")
    ax_c.legend(fontsize=8, loc="upper left")
    ax_c.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def _platens_y(result: TestResult) -> tuple[float, float] | None:
    sim = result.simulation
    assert sim is not None  # a test's result keeps its simulation
    pts = sim.platen_points
    return None if len(pts) < 2 else (float(pts[0, 1]), float(pts[1, 1]))


def fracture_figure(result: TestResult, title: str = "") -> Figure:
    """The sample at the end: fragments by colour, intact bonds, broken bonds
    as crosses at their rupture point coloured by mode."""
    sim = result.simulation
    assert sim is not None and result.bond_rows is not None  # a test's result keeps its simulation and bonds
    labels = fragments(len(sim.radii), result.bond_rows, sim.bond_intact)
    broken = [(e.position[0], e.position[1], m) for e, m in zip(result.events, result.modes)]
    fig = plots.fracture_figure(sim.positions, sim.radii, result.bond_rows, sim.bond_intact, labels, broken,
                                _platens_y(result), None, None, title)
    ax = fig.axes[0]
    low, high = ax.get_ylim()
    for point in sim.platen_points[2:]:  # the biaxial side walls
        ax.plot([point[0], point[0]], [low, high], color="0.3", lw=4, solid_capstyle="butt")
    return fig


def confinement_folder(confining: float) -> str:
    """The subfolder of one confinement of a biaxial test: ``confining_1000000Pa``."""
    return f"confining_{int(confining)}Pa" if confining == int(confining) else f"confining_{confining!r}Pa"


def curve_columns(kind: str, confining: Sequence[float] = ()) -> list[str]:
    """The columns of a test's curve.csv (lateral_stress_Pa for biaxial
    only); biaxial: each confinement's, as ``confining_<Pa>Pa/COLUMN``."""
    if kind != "biaxial":
        return [k for k in CURVE_COLUMNS if k != "lateral_stress_Pa"]
    return [f"{confinement_folder(c)}/{k}" for c in confining for k in CURVE_COLUMNS]


def read_curves(folder: str | Path) -> dict[str, np.ndarray]:
    """The curves a test wrote into ``folder`` by :func:`curve_columns`'
    names: its curve.csv, or each confinement's."""
    from grainlink.results import _read_table

    folder = Path(folder)
    if (folder / "curve.csv").is_file():
        return {k: np.asarray(v, dtype=float) for k, v in _read_table(folder / "curve.csv").items()}
    out = {}
    for sub in sorted(folder.glob("confining_*Pa")):
        out.update({f"{sub.name}/{k}": np.asarray(v, dtype=float) for k, v in _read_table(sub / "curve.csv").items()})
    return out


def write_test(result: TestResult, out: str | Path, title: str = "", movie: bool = False) -> dict[str, Path]:
    """Writes a test into ``out``; biaxial: ``summary.json`` (the fit) and
    one subfolder ``confining_<Pa>`` per confinement."""
    out = Path(out)
    if result.confinements:
        files = {"summary": write_json(out / "summary.json", result.summary)}
        for r in result.confinements:
            c = r.summary["confining_stress_Pa"]
            sub = out / confinement_folder(c)
            for k, p in write_test(r, sub, f"{title}, σ3 = {r.summary['confining_stress_Pa'] / 1e6:.4g} MPa", movie).items():
                files[f"{sub.name}/{k}"] = p
        return files
    c = result.curve
    # lateral_stress_Pa where it applies (biaxial): a column of the test's own values only.
    columns = [k for k in CURVE_COLUMNS if k != "lateral_stress_Pa" or np.isfinite(c[k]).any()]
    files = {
        "curve": write_csv(out / "curve.csv", columns, zip(*(c[k].tolist() for k in columns))),
        "summary": write_json(out / "summary.json", result.summary),
        "events": write_csv(out / "events.csv", EVENT_COLUMNS,
                            ([e.time, e.step, e.bond_id, e.grain_i, e.grain_j, e.position[0], e.position[1], e.normal_force,
                              e.tangential_force, e.moment, *e.terms, e.zeta, e.energy, m]
                             for e, m in zip(result.events, result.modes))),
    }
    fig = curve_figure(result, title or result.test)
    files["curve_plot"] = save_figure(fig, out / "curve.png")
    plots.plt.close(fig)
    s = result.summary
    fig = fracture_figure(result, f"{title or result.test}: {s['cracks']['total']} cracks")
    files["fracture"] = save_figure(fig, out / "fracture.png")
    plots.plt.close(fig)
    if movie and result.snapshots:
        from grainlink.movies import write_movie

        sim = result.simulation
        assert sim is not None and result.bond_rows is not None  # a test's result keeps its simulation and bonds
        files["movie"] = write_movie(out / "movie", result.snapshots, sim.radii, result.bond_rows, sim.bond_ids, result.events,
                                     (c["platen_displacement_m"], c["platen_force_N"]), title or result.test,
                                     platens=result.test != "tension")
    return files
