"""The standard material tests on a bonded sample (docs/material-tests.md):
``ucs`` (unconfined compression between rigid platens), ``tension`` (direct
tension by the grains of two end bands), ``brazilian`` (diametral compression
of a disc) and ``biaxial`` (axial compression under a lateral stress held by
servo-controlled side walls, with the Mohr–Coulomb fit of the peaks).

Every test is strain-controlled and quasi-static by construction: unless a
strain rate is given, it is chosen from the sample's height and the bonds'
wave speed (:func:`quasi_static_strain_rate`). Each runs through
:class:`~grainlink.simulation.Simulation` in chunks of steps, by the one
driver shared by the four tests (material_drive.py), and gives a
:class:`TestResult` (the curve, the rupture events, the summary);
:mod:`grainlink.material_outputs` writes them. SI units throughout; stresses
are forces over (width × L), L the cylinders' out-of-plane length; strains
are positive in the loading sense (shortening in compression, lengthening in
tension).

The modules: material_settings (TestSettings, TestResult), material_quantities
(geometry, rates, elastic constants, Mohr–Coulomb), material_drive (the loop),
material_platens (ucs, brazilian), material_tension, material_biaxial (the
servo-controlled side walls), material_run (one run and its summary),
material_scenario (``--sample`` files and the ``[test]`` table). This module
holds the four tests' functions and re-exports the public names.
"""

from __future__ import annotations

from typing import Callable, Iterable

from grainlink.material_biaxial import SERVO_STEP_FRACTION, biaxial_summary, confinements
from grainlink.material_quantities import (EDGE_FRACTION, Geometry, brazilian_stress, crack_mode, edge_grains,
                                           elastic_constants, inertial_number, lateral_strain_of, mohr_coulomb,
                                           quasi_static_strain_rate, wave_speed)
from grainlink.material_run import _run, _with_rate_check
from grainlink.material_scenario import load_sample, run_section
from grainlink.material_settings import (CURVE_COLUMNS, DEFAULT_CONFINING, POINTS_PER_TRANSIT, TESTS, WAVE_TRANSITS, TestResult,
                                         TestSettings)
from grainlink.material_tension import BAND_RADII
from grainlink.materials import BondMaterial
from grainlink.sample import Sample

__all__ = ["BAND_RADII", "CURVE_COLUMNS", "DEFAULT_CONFINING", "EDGE_FRACTION", "POINTS_PER_TRANSIT", "SERVO_STEP_FRACTION", "TESTS",
           "WAVE_TRANSITS", "Geometry", "TestResult", "TestSettings", "biaxial", "brazilian", "brazilian_stress",
           "crack_mode", "edge_grains", "elastic_constants", "inertial_number", "lateral_strain_of", "load_sample",
           "mohr_coulomb", "quasi_static_strain_rate", "run_section", "tension", "ucs",
           "wave_speed"]


def ucs(sample: Sample, material: BondMaterial | None = None, settings: TestSettings | None = None, *,
        length: float | None = None, check_rate: bool = False) -> TestResult:
    """Unconfined compression between two rigid platens, the upper one moving
    down at ε̇ H: E, ν, the peak stress σ_c = F/(W L) and the crack history.
    ``length``: L (m), default the material's grain length."""
    return _with_rate_check("ucs", lambda s: _run("ucs", sample, material, s, length), settings, check_rate)


def tension(sample: Sample, material: BondMaterial | None = None, settings: TestSettings | None = None, *,
            length: float | None = None, check_rate: bool = False) -> TestResult:
    """Direct tension: the end bands (``settings.band``, default 2 largest
    radii) driven apart; the tensile strength σ_t = F_peak/(W L)."""
    return _with_rate_check("tension", lambda s: _run("tension", sample, material, s, length), settings, check_rate)


def brazilian(sample: Sample, material: BondMaterial | None = None, settings: TestSettings | None = None, *,
              length: float | None = None, check_rate: bool = False) -> TestResult:
    """Diametral compression of a disc-shaped sample between platens; the
    indirect tensile strength σ_t = 2F_peak/(π D L)."""
    return _with_rate_check("brazilian", lambda s: _run("brazilian", sample, material, s, length), settings, check_rate)


def biaxial(sample: Sample, material: BondMaterial | None = None, settings: TestSettings | None = None, *,
            confining: float | Iterable[float] = DEFAULT_CONFINING, length: float | None = None, check_rate: bool = False) -> TestResult:
    """Axial compression at ε̇ under each lateral stress of ``confining``
    (Pa, compression positive), held by two servo-controlled frictionless
    side walls; the Mohr–Coulomb fit of the peaks (≥ 2 confinements) gives
    the cohesion and the friction angle. One result per confinement in
    ``confinements``."""
    def at(c: float) -> Callable[[TestSettings], TestResult]:
        return lambda s: _run("biaxial", sample, material, s, length, float(c))

    results = [_with_rate_check("biaxial", at(c), settings, check_rate) for c in confinements(confining)]
    return TestResult("biaxial", {}, [], [], biaxial_summary(results), None, confinements=results)
