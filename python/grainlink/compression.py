"""Compression of a bonded sample between two rigid platens at constant
velocity until ruin (MODEL.md §7): the upper platen moves down, the lower
one is fixed, the platens are not glued to the sample."""

from __future__ import annotations

import time
from typing import Any, Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from grainlink import laws
from grainlink._core import InputError, SimulationError, __version__
from grainlink.sample import Material, Sample
from grainlink.samples import delenne2002, platens_around
from grainlink.loop import StopConditions, run_loop
from grainlink.schema import engine_default
from grainlink.simulation import BondBroken, Simulation

#: Grain material (index 0: the engine's default, aluminium) and platen material (index 1).
ALUMINIUM = Material()
STEEL = Material("steel platen", 7800.0)


@dataclass
class CompressionSettings:
    """Parameters of a compression test (SI).

    speed: upper platen velocity (m/s); platen_friction, grain_friction: μ;
    contact_law: a contact law of :mod:`grainlink.laws` (default the paper's
    ViscousCoulomb); local_damping: α of the grain motion (0.7, as PFC's
    default: it vanishes at equilibrium, so it leaves the static stiffness
    unchanged); ruin_fraction: the test stops when, after a rupture, the force
    falls below this fraction of its peak; max_displacement: travel limit (m);
    record_travel: platen travel between two curve points (m);
    snapshot_travel: travel between two snapshots of the grains (m), None for none.
    """

    speed: float = 0.01
    platen_friction: float = engine_default("friction.default")
    grain_friction: float = engine_default("friction.default")
    contact_law: laws.Law | None = None
    local_damping: float = 0.7
    dt_fraction: float = engine_default("dt_fraction")
    ruin_fraction: float = 0.2
    max_displacement: float = 2e-3
    record_travel: float = 2e-7
    snapshot_travel: float | None = None
    threads: int = 1

    def check(self) -> None:
        if not (self.speed > 0 and np.isfinite(self.speed)):
            raise InputError(f"invalid speed: got {self.speed}, expected a platen velocity > 0 (m/s)")
        for name in ("platen_friction", "grain_friction"):
            v = getattr(self, name)
            if not (v >= 0 and np.isfinite(v)):
                raise InputError(f"invalid {name}: got {v}, expected a friction coefficient ≥ 0")
        if not 0 < self.ruin_fraction < 1:
            raise InputError(f"invalid ruin_fraction: got {self.ruin_fraction}, expected a fraction in (0, 1)")
        if not self.max_displacement > 0:
            raise InputError(f"invalid max_displacement: got {self.max_displacement}, expected a travel > 0 (m)")


@dataclass
class CompressionResult:
    """The curve (upper platen travel, its reaction force, broken bonds,
    kinetic-to-elastic ratio), the rupture events and the summary."""

    displacement: np.ndarray  #: m
    force: np.ndarray  #: N
    broken_bonds: np.ndarray
    kinetic_to_elastic: np.ndarray
    events: list[BondBroken]
    summary: dict[str, Any] = field(default_factory=dict)
    simulation: Simulation | None = None
    #: snapshots of the grains: dicts of time (s), displacement (m), force (N),
    #: positions (N, 2), angles (N,), bond_intact (M,)
    snapshots: list[dict[str, Any]] = field(default_factory=list)


def initial_stiffness(displacement: np.ndarray, force: np.ndarray, low: float = 0.1, high: float = 0.5) -> float:
    """Initial slope of the curve (N/m): least-squares line through the
    points before the peak whose force lies between ``low`` and ``high``
    times the peak force."""
    ip = int(np.argmax(force))
    peak = force[ip]
    sel = (np.arange(len(force)) < ip) & (force >= low * peak) & (force <= high * peak)
    if sel.sum() < 3:
        return float("nan")
    return float(np.polyfit(displacement[sel], force[sel], 1)[0])


def compress(sample: Sample | None = None, settings: CompressionSettings | None = None,
             progress: Callable[[float, float, int], None] | None = None) -> CompressionResult:
    """Compresses ``sample`` (default: the paper's intact 33-disc sample)
    until ruin. ``progress``: an optional callable(displacement, force,
    broken) called at every recorded point. A run that goes non-physical
    raises SimulationError with ``.result``: the curve up to the last
    point, its summary's ``status`` ``diverged`` and ``error`` the message."""
    s = settings or CompressionSettings()
    s.check()
    sample = sample if sample is not None else delenne2002()
    sim = Simulation(
        sample,
        contact_law=s.contact_law,
        materials=[ALUMINIUM, STEEL],
        friction={(0, 0): s.grain_friction, (0, 1): s.platen_friction, (1, 1): 0.0},
        platens=platens_around(sample, s.speed, material=1),
        local_damping=s.local_damping,
        dt_fraction=s.dt_fraction,
        threads=s.threads,
    )
    every = max(1, int(round(s.record_travel / (s.speed * sim.dt))))
    disp, force, broken, ke = [0.0], [0.0], [0], [0.0]
    snapshots: list[dict[str, Any]] = []
    snap_every = None if s.snapshot_travel is None else max(1, int(round(s.snapshot_travel / s.record_travel)))

    def snapshot(d: float, f: float) -> None:
        snapshots.append({"time": sim.time, "displacement": d, "force": f, "positions": sim.positions,
                          "angles": sim.angles, "bond_intact": sim.bond_intact})

    if snap_every is not None:
        snapshot(0.0, 0.0)
    # The upper platen (1) watched: ruin, or its travel limit.
    stops = StopConditions(platen=1, platen_travel=s.max_displacement, force_drop=s.ruin_fraction, every=every)

    def record(sim: Simulation) -> None:
        d = -float(sim.platen_displacements[1, 1])
        f = float(sim.platen_normal_forces[1])
        b = sim.broken_bonds
        disp.append(d)
        force.append(f)
        broken.append(b)
        ke.append(sim.kinetic_to_elastic())
        if progress is not None:
            progress(d, f, b)
        if snap_every is not None and (len(disp) % snap_every == 0 or stops.reached(sim) is not None):
            snapshot(d, f)

    started = time.perf_counter()
    diverged = None
    try:
        run_loop(sim, stops, record)
    except SimulationError as e:
        diverged = e
    peak = stops.peak_force
    wall = time.perf_counter() - started
    result = CompressionResult(np.array(disp), np.array(force), np.array(broken), np.array(ke), sim.events,
                               simulation=sim, snapshots=snapshots)
    ip = int(np.argmax(result.force))
    first = int(np.argmax(result.broken_bonds > 0)) if result.broken_bonds[-1] > 0 else None
    energy = sim.energy()
    result.summary = {
        "grainlink_version": __version__,
        "status": "finished" if diverged is None else "diverged",
        "error": None if diverged is None else str(diverged),
        "stiffness_N_per_m": initial_stiffness(result.displacement, result.force),
        "peak_force_N": float(result.force[ip]),
        "displacement_at_peak_m": float(result.displacement[ip]),
        "broken_bonds": int(result.broken_bonds[-1]),
        "bonds": int(len(sample.bonds)),
        "grains": int(len(sample)),
        "force_at_first_rupture_N": None if first is None else float(result.force[first]),
        "final_displacement_m": float(result.displacement[-1]),
        "stopped_by": "divergence" if diverged is not None else "ruin" if result.force[-1] < s.ruin_fraction * peak else "displacement limit",
        "settings": {
            "speed_m_per_s": s.speed,
            "platen_friction": s.platen_friction,
            "grain_friction": s.grain_friction,
            "contact_law": sim.config["contact_law"],
            "bond_law": sim.config["bond_law"],
            "criterion": sim.config["criterion"],
            "local_damping": s.local_damping,
            "dt_s": sim.dt,
            "ruin_fraction": s.ruin_fraction,
            "max_displacement_m": s.max_displacement,
        },
        "steps": int(sim.step),
        "wall_time_s": wall,
        "energy_balance_error_J": energy.balance_error,
        "external_work_J": energy.external_work,
    }
    if diverged is not None:
        setattr(diverged, "result", result)  # the curve so far rides on the engine's exception
        raise diverged
    return result


def write_compression(result: CompressionResult, out: str | Path, title: str = "compression") -> dict[str, Path]:
    """Writes ``curve.csv`` (displacement_m, force_N, broken_bonds),
    ``summary.json`` and ``curve.png`` into ``out``, each atomically."""
    from grainlink.io import write_csv, write_json, save_figure
    from grainlink.plots import force_displacement_figure

    out = Path(out)
    paths = {
        "curve": write_csv(out / "curve.csv", ["displacement_m", "force_N", "broken_bonds"],
                           zip(result.displacement.tolist(), result.force.tolist(), result.broken_bonds.tolist())),
        "summary": write_json(out / "summary.json", result.summary),
    }
    fig = force_displacement_figure(result.displacement, result.force, result.broken_bonds, result.summary, title)
    paths["plot"] = save_figure(fig, out / "curve.png")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return paths
