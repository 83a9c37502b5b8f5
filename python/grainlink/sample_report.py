"""The report of a sample (sample.json) and its files (grains.csv, bonds.csv,
sample.png): what docs/material-tests.md defines, computed from the sample.

- porosity n = 1 − Σ πR² / A (2D: the discs' area over the region's, A the
  region's area, or for a sample without a region the bounding box of its discs);
- coordination number Z = 2 M / N (bonds per disc); the mechanical one
  Z_m = 2 M' / N' over the discs left once the rattlers — discs with fewer
  than 3 bonds, removed repeatedly (in 2D a frictionless disc needs 3
  contacts to be held) — are taken out;
- fabric tensor φ = <n ⊗ n> over the bonds' unit normals n, eigenvalues
  φ1 ≥ φ2 (φ1 + φ2 = 1), anisotropy a = 2 (φ1 − φ2) / (φ1 + φ2): the a of
  E(θ) = (1 + a cos 2(θ − θ_a)) / 2π (Rothenburg & Bathurst 1989), θ_a the
  major direction;
- size distribution: d10, d50, d90 the diameters below which 10, 50, 90% of
  the discs' mass lies (the sieve convention), and a histogram of radii.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from grainlink.io import save_figure, write_csv, write_json

if TYPE_CHECKING:
    from grainlink.genesis import CompactedSample
    from grainlink.sample import Sample
    from grainlink.scenario import SampleSection


def rattlers(n: int, slot_i: np.ndarray, slot_j: np.ndarray, least: int = 3, walls: np.ndarray | None = None) -> np.ndarray:
    """(N,) True for the discs with fewer than ``least`` contacts (bonds,
    and ``walls`` (N,) contacts with the region's walls) once the others
    with fewer are removed, repeatedly."""
    out = np.zeros(n, dtype=bool)
    keep = np.ones(len(slot_i), dtype=bool)
    walls = np.zeros(n, dtype=np.int64) if walls is None else walls
    while True:
        deg = np.bincount(slot_i[keep], minlength=n) + np.bincount(slot_j[keep], minlength=n) + walls
        new = (deg < least) & ~out
        if not new.any():
            return out
        out |= new
        keep &= ~out[slot_i] & ~out[slot_j]


def wall_contacts(pos: np.ndarray, rad: np.ndarray, region: dict[str, Any], gap: float) -> np.ndarray:
    """(N,) number of walls of the region each disc touches (gap below ``gap``, m)."""
    if region.get("disc") is not None:
        x, y, r = region["disc"]
        touching: np.ndarray = (r - np.hypot(pos[:, 0] - x, pos[:, 1] - y) < rad + gap).astype(np.int64)
        return touching
    v = np.asarray(region["vertices"])
    e = np.roll(v, -1, axis=0) - v
    t = np.clip(((pos[:, None, :] - v[None]) * e[None]).sum(-1) / (e * e).sum(-1)[None], 0, 1)
    d = np.linalg.norm(pos[:, None, :] - (v[None] + t[..., None] * e[None]), axis=-1)
    count: np.ndarray = (d < rad[:, None] + gap).sum(axis=1).astype(np.int64)
    return count


def fabric(normals: np.ndarray) -> dict[str, Any]:
    """Fabric tensor φ = <n ⊗ n> of unit normals (M, 2), its anisotropy
    a = 2 (φ1 − φ2)/(φ1 + φ2) and major direction θ_a (degrees, in (−90, 90])."""
    if len(normals) == 0:
        return {"fabric_tensor": None, "fabric_anisotropy": None, "fabric_direction_deg": None}
    phi = normals.T @ normals / len(normals)
    w, v = np.linalg.eigh(phi)
    major = v[:, 1]
    angle = float(np.degrees(np.arctan2(major[1], major[0])))
    angle = angle - 180.0 if angle > 90 else (angle + 180.0 if angle <= -90 else angle)
    return {"fabric_tensor": {"xx": float(phi[0, 0]), "yy": float(phi[1, 1]), "xy": float(phi[0, 1])},
            "fabric_anisotropy": float(2 * (w[1] - w[0]) / (w[1] + w[0])), "fabric_direction_deg": angle}


def size_distribution(radii: np.ndarray, bins: int = 20) -> dict[str, Any]:
    """d10/d50/d90 by mass (diameters, m), and a histogram of radii (m)."""
    order = np.sort(radii)
    mass = np.cumsum(order**2) / np.sum(order**2)
    d = {f"d{q}_m": float(2 * order[min(len(order) - 1, int(np.searchsorted(mass, q / 100)))]) for q in (10, 50, 90)}
    edges = np.linspace(order[0], order[-1], bins + 1) if order[-1] > order[0] else np.array([order[0], order[0] * (1 + 1e-12)])
    count, _ = np.histogram(radii, edges)
    m, _ = np.histogram(radii, edges, weights=radii**2)
    return {**d, "radius_min_m": float(order[0]), "radius_max_m": float(order[-1]), "radius_mean_m": float(order.mean()),
            "histogram": {"radius_edges_m": edges.tolist(), "count": count.tolist(), "mass_fraction": (m / m.sum()).tolist()}}


def report(sample: Sample, section: SampleSection, region: dict[str, Any] | None = None, compaction: dict[str, Any] | None = None, drawn: np.ndarray | None = None, seed: int = 0,
           wall_time_s: float | None = None) -> dict[str, Any]:
    """sample.json's content (module docstring; docs/material-tests.md)."""
    pos, rad = sample.positions, sample.radii
    n = len(rad)
    slot = {int(g): k for k, g in enumerate(sample.ids)}
    si = np.array([slot[int(g)] for g in sample.bonds[:, 1]], dtype=np.int64)
    sj = np.array([slot[int(g)] for g in sample.bonds[:, 2]], dtype=np.int64)
    d = pos[sj] - pos[si]
    dist = np.hypot(d[:, 0], d[:, 1]) if len(d) else np.zeros(0)
    normals = d / np.where(dist > 0, dist, 1.0)[:, None] if len(d) else np.zeros((0, 2))
    if region is None:
        lo, hi = (pos - rad[:, None]).min(axis=0), (pos + rad[:, None]).max(axis=0)
        area, where = float(np.prod(hi - lo)), "bounding box of the discs"
    else:
        area, where = region["area_m2"], "region"
    rat = rattlers(n, si, sj, walls=None if region is None else wall_contacts(pos, rad, region, section.gap_tolerance))
    kept = ~rat[si] & ~rat[sj]
    overlap = rad[si] + rad[sj] - dist
    out = {
        "generator": section.generator,
        "seed": int(seed),
        "grains": int(n),
        "bonds": int(len(si)),
        "area_m2": area,
        "area_of": where,
        "length_m": float(section.length),
        "gap_tolerance_m": float(section.gap_tolerance),
        "porosity": float(1.0 - np.sum(np.pi * rad**2) / area),
        "coordination_number": float(2 * len(si) / n),
        "mechanical_coordination_number": float(2 * kept.sum() / max(1, (~rat).sum())),
        "rattlers": int(rat.sum()),
        "rattler_fraction": float(rat.mean()),
        **fabric(normals),
        "size_distribution": size_distribution(rad),
        "largest_overlap_m": float(max(0.0, overlap.max())) if len(overlap) else 0.0,
        "mean_overlap_m": float(np.mean(np.maximum(overlap, 0.0))) if len(overlap) else 0.0,
    }
    if region is not None:
        out["region"] = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in region.items() if v is not None}
    if compaction is not None:
        out["size_distribution"]["distribution"] = section.distribution
        out["size_distribution"]["radius_scale"] = compaction["scale"]
        out["compaction"] = {
            "method": "radius expansion in the fixed region, frictionless, FIRE minimiser (grainlink.genesis)",
            "confining_stress_Pa": float(section.confining_stress),
            "mean_stress_Pa": compaction["mean_stress_Pa"],
            "wall_stress_Pa": compaction["wall_stress_Pa"],
            "stress_Pa": dict(zip(("xx", "yy", "xy"), compaction["stress_Pa"])),
            "stress_tolerance": 0.02,
            "kinetic_ratio": compaction["kinetic_ratio"],
            "steps": compaction["steps"],
            "stage_steps": compaction["stage_steps"],
            "radius_scale": compaction["scale"],
            "wall_time_s": wall_time_s,
        }
    return out


def write_sample(sample: CompactedSample, folder: str | Path, title: str = "") -> dict[str, Path]:
    """grains.csv (id,x_m,y_m,radius_m,material), bonds.csv
    (id,grain_i,grain_j), sample.json and sample.png into ``folder``: the
    formats the ``file`` generator reads. Returns {name: path}."""
    folder = Path(folder)
    files = {
        "grains": write_csv(folder / "grains.csv", ["id", "x_m", "y_m", "radius_m", "material"],
                            ((int(i), float(x), float(y), float(r), int(m)) for i, (x, y), r, m
                             in zip(sample.ids, sample.positions, sample.radii, sample.materials))),
        "bonds": write_csv(folder / "bonds.csv", ["id", "grain_i", "grain_j"], (tuple(int(v) for v in b) for b in sample.bonds)),
        "report": write_json(folder / "sample.json", sample.report),
    }
    files["figure"] = plot_sample(sample, folder / "sample.png", title)
    return files


def plot_sample(sample: Sample, path: str | Path, title: str = "") -> Path:
    """Discs (grey) and bonds (lines between centres), the region's outline."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection, LineCollection
    from matplotlib.patches import Circle

    pos, rad = sample.positions, sample.radii
    fig, ax = plt.subplots(figsize=(7, 7))
    ax.add_collection(EllipseCollection(2 * rad, 2 * rad, np.zeros(len(rad)), units="xy", offsets=pos,
                                        offset_transform=ax.transData, facecolor="0.82", edgecolor="0.45",
                                        linewidth=0.3 if len(rad) < 5000 else 0.0))
    slot = {int(g): k for k, g in enumerate(sample.ids)}
    si = [slot[int(g)] for g in sample.bonds[:, 1]]
    sj = [slot[int(g)] for g in sample.bonds[:, 2]]
    ax.add_collection(LineCollection(list(np.stack([pos[si], pos[sj]], axis=1)), colors="tab:red",
                                     linewidths=0.6 if len(rad) < 5000 else 0.2))
    rep = getattr(sample, "report", None) or {}
    reg = rep.get("region")
    if reg and reg.get("vertices"):
        v = np.array(reg["vertices"] + reg["vertices"][:1])
        ax.plot(v[:, 0], v[:, 1], color="k", lw=0.8)
    elif reg and reg.get("disc"):
        x, y, r = reg["disc"]
        ax.add_patch(Circle((x, y), r, fill=False, color="k", lw=0.8))
    lo, hi = (pos - rad[:, None]).min(axis=0), (pos + rad[:, None]).max(axis=0)
    pad = 0.02 * float(np.max(hi - lo))
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if rep:
        a = rep.get("fabric_anisotropy")
        sub = (f"{rep['grains']} discs, {rep['bonds']} bonds; porosity {rep['porosity']:.3f}, Z {rep['coordination_number']:.2f}, "
               f"Z_m {rep['mechanical_coordination_number']:.2f}, anisotropy {a:.3f}" if a is not None else f"{rep['grains']} discs")
        ax.set_title((title + "\n" if title else "") + sub, fontsize=9)
    return save_figure(fig, path)
