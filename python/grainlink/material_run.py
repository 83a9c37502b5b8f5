"""One run of a material test (grainlink.material_tests): the inputs checked,
the test's driver (material_platens, material_tension, material_biaxial), its
curve and the summary of the reported quantities (docs/material-tests.md); and
the same test again at half the strain rate (``check_rate``). SI units."""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable

import numpy as np

from grainlink._core import InputError, SimulationError
from grainlink.compression import initial_stiffness
from grainlink.material_biaxial import _biaxial_test
from grainlink.material_platens import _check_disc, _platen_test
from grainlink.material_quantities import (Geometry, crack_mode, elastic_constants, inertial_number,
                                           quasi_static_strain_rate)
from grainlink.material_settings import CURVE_COLUMNS, WAVE_TRANSITS, TestResult, TestSettings
from grainlink.material_tension import _tension, end_bands
from grainlink.materials import BondMaterial
from grainlink.plots import TERM_NAMES
from grainlink.sample import Sample
from grainlink.simulation import Simulation


def _bond_rows(sim: Simulation) -> np.ndarray:
    row = {int(g): k for k, g in enumerate(sim.ids)}
    return np.array([(row[int(a)], row[int(b)]) for a, b in sim.bond_grains], dtype=int).reshape(-1, 2)


def check_inputs(test: str, sample: Sample, material: BondMaterial | None, settings: TestSettings | None,
                 length: float | None) -> tuple[BondMaterial, TestSettings, Geometry]:
    """What a test refuses before it runs (InputError): a material, settings
    out of bounds, a sample without bonds, a brazilian sample that is not a
    disc, tension end bands that leave no free grain. Returns the material,
    the settings (defaults filled in) and the sample's geometry."""
    material = material or BondMaterial()
    settings = settings or TestSettings()
    if not isinstance(material, BondMaterial):
        raise InputError(f"invalid material: got {type(material).__name__}, expected a BondMaterial (grainlink.materials)")
    if not isinstance(settings, TestSettings):
        raise InputError(f"invalid settings: got {type(settings).__name__}, expected a TestSettings")
    settings.check()
    if not isinstance(sample, Sample) or len(sample) < 2 or len(sample.bonds) == 0:
        raise InputError(f"invalid sample: expected a bonded sample of at least 2 grains, got "
                         f"{len(sample) if isinstance(sample, Sample) else type(sample).__name__} grains")
    geometry = Geometry.of(sample, length if length is not None else material.length)
    if test == "brazilian":
        _check_disc(sample, geometry)
    if test == "tension":
        end_bands(sample, geometry, settings.band)
    return material, settings, geometry


def _run(test: str, sample: Sample, material: BondMaterial | None, settings: TestSettings | None, length: float | None,
         confining: float | None = None) -> TestResult:
    material, settings, geometry = check_inputs(test, sample, material, settings, length)
    rate = settings.strain_rate if settings.strain_rate is not None else quasi_static_strain_rate(material, geometry, test)
    started = time.perf_counter()
    diverged = None
    try:
        if test == "tension":
            sim, rows, reason, snaps, extra = _tension(sample, material, settings, geometry, rate)
        elif test == "biaxial":
            assert confining is not None  # biaxial runs get their confinement (material_tests.biaxial)
            sim, rows, reason, snaps, extra = _biaxial_test(sample, material, settings, geometry, rate, confining)
        else:
            sim, rows, reason, snaps, extra = _platen_test(test, sample, material, settings, geometry, rate)
    except SimulationError as e:
        if getattr(e, "rows", None) is None:
            raise
        # The curve up to the divergence, for the record (summary status "diverged").
        diverged, sim, rows, reason, snaps, extra = e, getattr(e, "simulation"), getattr(e, "rows"), "divergence", None, {}
    wall = time.perf_counter() - started
    curve = {k: np.array([r[k] for r in rows], dtype=float) for k in CURVE_COLUMNS}
    strength = np.array([r["_strength"] for r in rows])
    ip = int(np.argmax(strength))
    events = sim.events
    modes = [crack_mode(e) for e in events]
    summary: dict[str, Any] = {"test": test, "status": "finished" if diverged is None else "diverged",
                     "error": None if diverged is None else str(diverged), "stopped_by": reason}
    summary.update(elastic_constants(curve, strength, ip))
    summary["peak_stress_Pa"] = float(curve["axial_stress_Pa"][ip])
    summary["strain_at_peak"] = float(curve["axial_strain"][ip])
    force = curve["platen_force_N"] - (curve["platen_force_N"][0] if confining else 0.0)
    summary["stiffness_N_per_m"] = initial_stiffness(curve["platen_displacement_m"], force)
    summary["peak_force_N"] = float(curve["platen_force_N"][ip])
    if test in ("tension", "brazilian"):
        summary["tensile_strength_Pa"] = summary["peak_stress_Pa"]
    if confining is not None:
        summary["confining_stress_Pa"] = confining
        summary["lateral_stress_at_peak_Pa"] = float(curve["lateral_stress_Pa"][ip])
        summary["peak_deviator_Pa"] = float(strength[ip])
    summary["cracks"] = {"total": len(events), **{m: modes.count(m) for m in TERM_NAMES}}
    summary["bonds"] = int(len(sample.bonds))
    summary["grains"] = int(len(sample))
    summary["sample"] = geometry.to_dict()
    summary["inertial_number"] = inertial_number(rate, geometry, material.density, summary["peak_stress_Pa"])
    loaded = (np.arange(len(strength)) <= ip) & (strength >= 0.1 * strength[ip])
    summary["kinetic_to_elastic_max_before_peak"] = float(np.max(curve["kinetic_to_elastic"][loaded])) if loaded.any() else None
    summary["settings"] = {
        "strain_rate_per_s": rate,
        "strain_rate_rule": None if settings.strain_rate is not None else
        f"one bond rupture strain in {WAVE_TRANSITS:g} wave transits over the height",
        "platen_speed_m_per_s": rate * geometry.height,
        "platen_friction": settings.platen_friction,
        "grain_friction": settings.grain_friction,
        "local_damping": settings.local_damping,
        "post_peak_fraction": settings.post_peak_fraction,
        "max_strain": settings.max_strain,
        "contact_law": sim.config["contact_law"],
        "bond_law": sim.config["bond_law"],
        "criterion": sim.config["criterion"],
        "density_kg_per_m3": material.density,
        "dt_s": sim.dt,
        **extra,
    }
    if confining is not None:
        summary["settings"]["servo_gain_fraction"] = settings.servo_gain_fraction
    summary["steps"] = int(sim.step)
    summary["wall_time_s"] = wall
    summary["particle_steps_per_s"] = len(sample) * sim.step / wall if wall > 0 else None
    result = TestResult(test, curve, events, modes, summary, sim, snaps or [], _bond_rows(sim))
    if diverged is not None:
        setattr(diverged, "result", result)  # the curve so far rides on the engine's exception
        raise diverged
    return result


def _with_rate_check(test: str, run: Callable[[TestSettings], TestResult], settings: TestSettings | None, check_rate: bool) -> TestResult:
    """Runs ``run(settings)``; with ``check_rate`` again at half the strain
    rate, and reports the change of the strength (``rate_check``)."""
    settings = settings or TestSettings()
    result = run(settings)
    if check_rate:
        half = dataclasses.replace(settings, strain_rate=0.5 * result.summary["settings"]["strain_rate_per_s"], movie=False)
        slow = run(half)
        key = "peak_deviator_Pa" if test == "biaxial" else "peak_stress_Pa"
        a, b = result.summary[key], slow.summary[key]
        rel = abs(a - b) / abs(b) if b else float("nan")
        result.summary["rate_check"] = {"strain_rate_per_s": half.strain_rate, key: b, "relative_difference": rel,
                                        "within_2_percent": bool(rel <= 0.02)}
    return result

