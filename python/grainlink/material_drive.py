"""The loop every material test runs through (grainlink.material_tests): the
test's :class:`~grainlink.simulation.Simulation`, the chunk of steps between
two points of its curve, the rows of the curve until a stop, the cumulated
cracks by mode and the movie's snapshots. SI units."""

from __future__ import annotations

from typing import Any, Callable, Sequence

from grainlink import laws
from grainlink._core import SimulationError
from grainlink.compression import STEEL
from grainlink.loop import StopConditions, run_loop
from grainlink.material_quantities import Geometry, _param, crack_mode, wave_speed
from grainlink.material_settings import POINTS_PER_TRANSIT, TestSettings
from grainlink.materials import BondMaterial
from grainlink.plots import TERM_NAMES
from grainlink.sample import Material, Platen, Sample
from grainlink.simulation import Simulation

#: A row of a test's curve, by column; the stop rule of a run (row, peak) -> reason or None.
Row = dict[str, Any]
Stop = Callable[[Row, float], str | None]
Snapshot = Callable[[Simulation, Row], dict[str, Any]]
#: What a test's run gives: the simulation, the curve's rows, the reason it stopped, the snapshots, extra summary keys.
TestRun = tuple[Simulation, list[Row], str | None, list[dict[str, Any]] | None, dict[str, Any]]


class _Curve:
    """The rows of a test's curve as the run loop makes them: after each
    chunk a row by ``measure(sim)`` (with ``_strength``, the quantity whose
    peak is the test's strength), the peak so far, the reason ``stop(row,
    peak)`` gives, and a snapshot of every ``stride``-th row for the movie."""

    def __init__(self, sim: Simulation, measure: Callable[[Simulation], Row], stop: Stop, snapshots: list[Any] | None,
                 snapshot: Snapshot | None) -> None:
        self.measure, self.stop, self.snapshots, self.snapshot = measure, stop, snapshots, snapshot
        self.rows = [measure(sim)]
        self.peak = self.rows[0]["_strength"]
        self.reason: str | None = None
        self.stride = 1
        if snapshots is not None:
            assert snapshot is not None  # given with snapshots
            snapshots.append(snapshot(sim, self.rows[0]))

    def after_chunk(self, sim: Simulation) -> None:
        row = self.measure(sim)
        self.rows.append(row)
        self.peak = max(self.peak, row["_strength"])
        self.reason = self.stop(row, self.peak)
        if self.snapshots is not None and (len(self.rows) % self.stride == 0 or self.reason):
            assert self.snapshot is not None  # given with snapshots
            self.snapshots.append(self.snapshot(sim, row))
            if len(self.snapshots) > 300:  # keep about 150 frames whatever the length
                del self.snapshots[1::2]
                self.stride *= 2


def _drive(sim: Simulation, chunk: int, measure: Callable[[Simulation], Row], stop: Stop, before: Callable[[Simulation], None] | None = None,
           snapshots: list[Any] | None = None, snapshot: Snapshot | None = None) -> tuple[list[Any], str | None]:
    """Runs ``sim`` through the one run loop (:func:`grainlink.loop.run_loop`)
    in chunks of ``chunk`` steps: ``before(sim)`` before each chunk (the servo
    targets), a row of the curve after it (:class:`_Curve`), until
    ``stop(row, peak)`` gives a reason. Returns the rows and the reason; a
    divergence raises SimulationError with ``.rows``."""
    curve = _Curve(sim, measure, stop, snapshots, snapshot)
    stops = StopConditions(until=lambda s: curve.reason is not None, every=chunk, origin=sim.step)
    try:
        run_loop(sim, stops, curve.after_chunk, before_chunk=before)
    except SimulationError as e:
        setattr(e, "rows", curve.rows)  # the curve so far rides on the engine's exception
        setattr(e, "simulation", sim)
        raise
    return curve.rows, curve.reason


def _post_peak(settings: TestSettings) -> Stop:
    def stop(row: Row, peak: float) -> str | None:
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

    def update(self, sim: Simulation) -> dict[str, Any]:
        if sim.broken_bonds > self.seen:
            for e in sim.events[self.seen:]:
                self.counts[crack_mode(e)] += 1
            self.seen = len(sim.events)
        return {f"cracks_{k}": v for k, v in self.counts.items()}


def _simulation(sample: Sample, material: BondMaterial, settings: TestSettings, geometry: Geometry, platens: Sequence[Platen] = (),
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


def _snapshot(sim: Simulation, row: Row) -> dict[str, Any]:
    return {"time": sim.time, "displacement": row["platen_displacement_m"], "force": row["platen_force_N"],
            "positions": sim.positions, "angles": sim.angles, "bond_intact": sim.bond_intact}
