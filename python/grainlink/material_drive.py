"""The loop every material test runs through (grainlink.material_tests): the
test's :class:`~grainlink.simulation.Simulation`, the chunk of steps between
two points of its curve, the rows of the curve until a stop, the cumulated
cracks by mode and the movie's snapshots. SI units."""

from __future__ import annotations


from grainlink import laws
from grainlink._core import SimulationError
from grainlink.compression import STEEL
from grainlink.material_quantities import Geometry, _param, crack_mode, wave_speed
from grainlink.material_settings import POINTS_PER_TRANSIT, TestSettings
from grainlink.materials import BondMaterial
from grainlink.plots import TERM_NAMES
from grainlink.sample import Material, Sample
from grainlink.simulation import Simulation


def _drive(sim: Simulation, chunk: int, measure, stop, before=None, snapshots: list | None = None, snapshot=None) -> tuple[list, str]:
    """Runs ``sim`` in chunks of ``chunk`` steps: ``before(sim)`` before each
    chunk (the servo targets), ``measure(sim)`` after it (a row of the curve,
    with ``_strength``, the quantity whose peak is the test's strength), until
    ``stop(row, peak)`` gives a reason. Returns the rows and the reason; a
    divergence raises SimulationError with ``.rows``."""
    rows = [measure(sim)]
    peak = rows[0]["_strength"]
    stride = 1
    if snapshots is not None:
        snapshots.append(snapshot(sim, rows[0]))
    while True:
        if before is not None:
            before(sim)
        try:
            sim.run(chunk)
        except SimulationError as e:
            e.rows, e.simulation = rows, sim
            raise
        row = measure(sim)
        rows.append(row)
        peak = max(peak, row["_strength"])
        reason = stop(row, peak)
        if snapshots is not None and (len(rows) % stride == 0 or reason):
            snapshots.append(snapshot(sim, row))
            if len(snapshots) > 300:  # keep about 150 frames whatever the length
                del snapshots[1::2]
                stride *= 2
        if reason:
            return rows, reason


def _post_peak(settings: TestSettings):
    def stop(row, peak):
        if row["_broken"] > 0 and peak > 0 and row["_strength"] < settings.post_peak_fraction * peak:
            return "post-peak"
        if row["axial_strain"] >= settings.max_strain:
            return "strain limit"
        return None

    return stop


class _Cracks:
    """Cumulated cracks by mode, read from the simulation's new events."""

    def __init__(self) -> None:
        self.counts = dict.fromkeys(TERM_NAMES, 0)
        self.seen = 0

    def update(self, sim: Simulation) -> dict:
        if sim.broken_bonds > self.seen:
            for e in sim.events[self.seen:]:
                self.counts[crack_mode(e)] += 1
            self.seen = len(sim.events)
        return {f"cracks_{k}": v for k, v in self.counts.items()}


def _simulation(sample: Sample, material: BondMaterial, settings: TestSettings, geometry: Geometry, platens=(),
                dt: float | None = None) -> Simulation:
    contact = settings.contact_law or material.contact_law or laws.CundallStrack()
    return Simulation(sample, bond_law=material.bond_law, criterion=material.criterion, contact_law=contact,
                      materials=[Material("grains", material.density), STEEL],
                      friction={(0, 0): settings.grain_friction, (0, 1): settings.platen_friction, (1, 1): 0.0},
                      platens=platens, length=geometry.length, local_damping=settings.local_damping, dt=dt,
                      threads=settings.threads)


def _chunk(sim: Simulation, material: BondMaterial, geometry: Geometry, test: str) -> int:
    stiff = _param(material.bond_law, "tensile_stiffness" if test == "tension" else "compressive_stiffness")
    transit = geometry.height / wave_speed(material, geometry, stiff)
    return max(5, int(round(transit / POINTS_PER_TRANSIT / sim.dt)))


def _snapshot(sim, row):
    return {"time": sim.time, "displacement": row["platen_displacement_m"], "force": row["platen_force_N"],
            "positions": sim.positions, "angles": sim.angles, "bond_intact": sim.bond_intact}
