"""The settings and the result of a material test (grainlink.material_tests):
:class:`TestSettings`, :class:`TestResult`, the tests' names, the columns of
their curves and the loading rule's constants. SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from grainlink import laws
from grainlink._core import InputError
from grainlink.simulation import Simulation

TESTS = ("ucs", "tension", "brazilian", "biaxial")

#: The loading rule: straining the sample by one bond's rupture strain takes
#: this many transits of a compression wave over the sample's height.
#: Measured on lattices (docs/material-tests-runs.md): the half-rate check
#: moves the strengths by less than 2% at 300 (2.5% at 100).
WAVE_TRANSITS = 300.0
#: Points of the curve recorded per wave transit over the height.
POINTS_PER_TRANSIT = 2.0

CURVE_COLUMNS = ["axial_strain", "axial_stress_Pa", "lateral_strain", "volumetric_strain", "lateral_stress_Pa",
                 "platen_displacement_m", "platen_force_N", "cracks_traction", "cracks_shear", "cracks_moment",
                 "kinetic_to_elastic"]


@dataclass
class TestSettings:
    """Settings of a material test (SI).

    strain_rate: axial strain rate (1/s), None for :func:`quasi_static_strain_rate`;
    platen_friction: μ between grains and platens (0: lubricated ends, a
    uniform stress state); grain_friction: μ between grains; contact_law: a
    contact law of :mod:`grainlink.laws` (default the elastic–frictional
    ``CundallStrack``, unless the material gives one); local_damping: α of the
    grain motion (0.7, PFC's default: it vanishes at equilibrium);
    post_peak_fraction: the test stops once the stress has fallen below this
    fraction of its peak after a rupture; max_strain: it stops at this axial
    strain anyway; band: thickness (m) of the tension test's driven end bands
    (default 2 largest radii); servo_gain_fraction: the side walls' servo
    gain of the biaxial test as a fraction of the stable one (see
    :func:`_servo`); movie: keep snapshots for a movie; threads: the
    engine's threads (the same bits for any number).
    """

    __test__ = False  # not a pytest class, whatever its name

    strain_rate: float | None = None
    platen_friction: float = 0.0
    grain_friction: float = 0.3
    contact_law: laws.Law | None = None
    local_damping: float = 0.7
    post_peak_fraction: float = 0.8
    max_strain: float = 0.05
    band: float | None = None
    servo_gain_fraction: float = 1.0
    movie: bool = False
    threads: int = 1

    def check(self) -> None:
        def bad(name, v, expected):
            raise InputError(f"invalid {name}: got {v!r}, expected {expected}")

        def number(v):
            return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)

        if self.strain_rate is not None and not (number(self.strain_rate) and self.strain_rate > 0):
            bad("strain_rate", self.strain_rate, "a finite strain rate > 0 (1/s)")
        for name in ("platen_friction", "grain_friction"):
            v = getattr(self, name)
            if not (number(v) and v >= 0):
                bad(name, v, "a finite friction coefficient ≥ 0")
        if not (number(self.local_damping) and 0 <= self.local_damping < 1):
            bad("local_damping", self.local_damping, "a damping coefficient in [0, 1)")
        if not (number(self.post_peak_fraction) and 0 < self.post_peak_fraction < 1):
            bad("post_peak_fraction", self.post_peak_fraction, "a fraction in (0, 1)")
        if not (number(self.max_strain) and 0 < self.max_strain < 1):
            bad("max_strain", self.max_strain, "a strain in (0, 1)")
        if self.band is not None and not (number(self.band) and self.band > 0):
            bad("band", self.band, "a thickness > 0 (m)")
        if not (number(self.servo_gain_fraction) and 0 < self.servo_gain_fraction <= 1):
            bad("servo_gain_fraction", self.servo_gain_fraction, "a fraction in (0, 1]")


@dataclass
class TestResult:
    """A test's curve (columns of :data:`CURVE_COLUMNS`, each an array), its
    rupture events with their modes, and its summary."""

    __test__ = False

    test: str
    curve: dict
    events: list
    modes: list
    summary: dict
    simulation: Simulation | None = None
    snapshots: list = field(default_factory=list)
    bond_rows: np.ndarray | None = None
    #: biaxial: one TestResult per confinement
    confinements: list = field(default_factory=list)
