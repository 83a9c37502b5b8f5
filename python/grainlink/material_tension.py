"""Direct tension (grainlink.material_tests.tension): the grains of two end
bands driven apart, translation and rotation prescribed, no platens. SI units."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

from grainlink._core import InputError
from grainlink.material_drive import Row, TestRun, _chunk, _Cracks, _drive, _post_peak, _simulation, _snapshot
from grainlink.material_quantities import edge_grains, lateral_strain_of
from grainlink.simulation import Simulation

if TYPE_CHECKING:
    from grainlink.material_quantities import Geometry
    from grainlink.material_settings import TestSettings
    from grainlink.materials import BondMaterial
    from grainlink.sample import Sample

#: Thickness of the end bands of the tension test, in largest radii.
BAND_RADII = 2.0


def end_bands(sample: Sample, geometry: Geometry, band: float | None) -> tuple[float, np.ndarray, np.ndarray]:
    """The thickness (m; default :data:`BAND_RADII` largest radii) and the
    rows of the grains of the top and bottom end bands: those whose centres
    lie within it of the sample's top (bottom). InputError if a band holds
    no grain, or they meet, or leave no free grain between them."""
    band = band if band is not None else BAND_RADII * geometry.r_max
    p = sample.positions
    top = np.flatnonzero(p[:, 1] > geometry.ymax - band)
    bottom = np.flatnonzero(p[:, 1] < geometry.ymin + band)
    if len(top) == 0 or len(bottom) == 0 or np.intersect1d(top, bottom).size or len(top) + len(bottom) >= len(sample):
        raise InputError(f"invalid band: got {band:.6g} m, which leaves no free grain between the end bands or no grain "
                         f"in one (sample height {geometry.height:.6g} m); expected a thickness below half the height holding grains")
    return band, top, bottom


def _tension(sample: Sample, material: BondMaterial, settings: TestSettings, geometry: Geometry, rate: float) -> TestRun:
    """Direct tension: the grains whose centres lie within the band of the top
    (bottom) of the sample are driven up (down) at half the speed each,
    translation and rotation prescribed; the rest is free, no platens. The
    force is the mean of the two bands' reactions."""
    H, W, L = geometry.height, geometry.width, geometry.length
    band, top, bottom = end_bands(sample, geometry, settings.band)
    speed = rate * H
    driven = dataclasses.replace(sample, fixed_translation=sample.fixed_translation.copy(), fixed_rotation=sample.fixed_rotation.copy(),
                                 velocities=sample.velocities.copy(), angular_velocities=sample.angular_velocities.copy())
    for band_rows, v in ((top, 0.5 * speed), (bottom, -0.5 * speed)):
        driven.fixed_translation[band_rows] = True
        driven.fixed_rotation[band_rows] = True
        driven.velocities[band_rows] = (0.0, v)
        driven.angular_velocities[band_rows] = 0.0
    sim = _simulation(driven, material, settings, geometry)
    left, right = edge_grains(sample)
    free = np.ones(len(sample), bool)
    free[top] = free[bottom] = False
    left, right = left[free[left]], right[free[right]]
    ref = sample.positions
    cracks = _Cracks()

    def measure(s: Simulation) -> dict[str, Any]:
        pos, f = s.positions, s.forces
        travel = float(np.mean(pos[top, 1] - ref[top, 1]) - np.mean(pos[bottom, 1] - ref[bottom, 1]))
        force = 0.5 * float(-np.sum(f[top, 1]) + np.sum(f[bottom, 1]))
        lat = lateral_strain_of(pos[:, 0] - ref[:, 0], left, right, W) if len(left) and len(right) else float("nan")
        row = {"platen_displacement_m": travel, "platen_force_N": force, "axial_strain": travel / H,
               "axial_stress_Pa": force / (W * L), "lateral_strain": lat, "lateral_stress_Pa": float("nan"),
               "kinetic_to_elastic": s.kinetic_to_elastic()}
        row["volumetric_strain"] = row["axial_strain"] + lat
        row.update(cracks.update(s))
        row["_broken"] = s.broken_bonds
        row["_strength"] = row["axial_stress_Pa"]
        return row

    chunk = _chunk(sim, material, geometry, "tension")
    snaps: list[dict[str, Any]] | None = [] if settings.movie else None
    rows, reason = _drive(sim, chunk, measure, _post_peak(settings), None, snaps, _snapshot)
    return sim, rows, reason, snaps, {"chunk_steps": chunk, "band_m": band, "band_grains": [int(len(bottom)), int(len(top))]}
