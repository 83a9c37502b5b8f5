"""The tests between platens (grainlink.material_tests): ``ucs`` and
``brazilian``, compression between a fixed lower platen and an upper one
moving down at ε̇ H, and the curve's row of a platen test, which the biaxial
test (grainlink.material_biaxial) shares. SI units."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from grainlink._core import InputError
from grainlink.material_drive import Row, TestRun, _chunk, _Cracks, _drive, _post_peak, _simulation, _snapshot
from grainlink.material_quantities import Geometry, brazilian_stress, edge_grains, lateral_strain_of
from grainlink.sample import Platen, Sample
from grainlink.simulation import Simulation

if TYPE_CHECKING:
    from grainlink.material_settings import TestSettings
    from grainlink.materials import BondMaterial


def _platens(geometry: Geometry, speed: float) -> list[Platen]:
    """Lower platen fixed (index 0), upper one moving down at ``speed`` (1)."""
    return [Platen(point=(0.0, geometry.ymin), normal=(0.0, 1.0), material=1),
            Platen(point=(0.0, geometry.ymax), normal=(0.0, -1.0), velocity=(0.0, -speed), material=1)]


def _platen_measure(test: str, sample: Sample, geometry: Geometry, confining: float | None, origin: dict[str, Any]) -> Callable[[Simulation], Row]:
    """The row of the curve of a platen test after a chunk: with ``confining``
    (Pa) the side walls (platens 2 and 3) give the lateral strain and stress;
    ``origin`` (travel, lateral strain) is subtracted (the biaxial test counts
    its strains from the isotropic state)."""
    H, W, L = geometry.height, geometry.width, geometry.length
    left, right = edge_grains(sample)
    ref = sample.positions
    cracks = _Cracks()

    def measure(s: Simulation) -> dict[str, Any]:
        d = s.platen_displacements
        travel = -float(d[1, 1]) - origin["travel"]
        force = 0.5 * float(s.platen_normal_forces[0] + s.platen_normal_forces[1])
        h = H + float(d[1, 1])
        row = {"platen_displacement_m": travel, "platen_force_N": force, "kinetic_to_elastic": s.kinetic_to_elastic()}
        if confining is None:
            widening = lateral_strain_of(s.positions[:, 0] - ref[:, 0], left, right, W)
            row["lateral_strain"] = -widening - origin["lateral"]
            row["lateral_stress_Pa"] = float("nan")
            width = W
        else:
            widening = float(d[3, 0] - d[2, 0]) / W
            row["lateral_strain"] = -widening - origin["lateral"]
            row["lateral_stress_Pa"] = 0.5 * float(s.platen_normal_forces[2] + s.platen_normal_forces[3]) / (h * L)
            width = W * (1 + widening)
        row["axial_strain"] = travel / H
        row["axial_stress_Pa"] = brazilian_stress(force, H, L) if test == "brazilian" else force / (width * L)
        row["volumetric_strain"] = row["axial_strain"] + row["lateral_strain"]
        row.update(cracks.update(s))
        row["_broken"] = s.broken_bonds
        lateral = row["lateral_stress_Pa"]
        row["_strength"] = row["axial_stress_Pa"] - (lateral if confining is not None else 0.0)
        return row

    return measure


def _platen_test(test: str, sample: Sample, material: BondMaterial, settings: TestSettings, geometry: Geometry, rate: float) -> TestRun:
    """ucs and brazilian: compression between the platens, no side walls."""
    platens = _platens(geometry, rate * geometry.height)
    sim = _simulation(sample, material, settings, geometry, platens)
    measure = _platen_measure(test, sample, geometry, None, {"travel": 0.0, "lateral": 0.0})
    chunk = _chunk(sim, material, geometry, test)
    snaps: list[dict[str, Any]] | None = [] if settings.movie else None
    rows, reason = _drive(sim, chunk, measure, _post_peak(settings), None, snaps, _snapshot)
    return sim, rows, reason, snaps, {"chunk_steps": chunk, "consolidation": None}


def _check_disc(sample: Sample, g: Geometry) -> None:
    """A Brazilian sample is a disc: width and height within 10% (or 4
    largest radii) of each other, and no grain reaching beyond the circle of
    their mean diameter by more than 2 largest radii (a square would, by
    0.2 D at its corners)."""
    centre = np.array([0.5 * (g.xmin + g.xmax), 0.5 * (g.ymin + g.ymax)])
    reach = float(np.max(np.linalg.norm(sample.positions - centre, axis=1) + sample.radii))
    d = 0.5 * (g.width + g.height)
    if abs(g.width - g.height) > max(4.0 * g.r_max, 0.1 * g.height) or reach > 0.5 * d + 2.0 * g.r_max:
        raise InputError(f"invalid sample: the brazilian test needs a disc-shaped sample, got one {g.width:.6g} m wide and "
                         f"{g.height:.6g} m high whose grains reach {reach:.6g} m from its centre (expected width and height "
                         f"within 10%, and no grain beyond the circle of diameter {d:.6g} m by more than 2 largest radii)")

