"""The settings and the result of a material test (grainlink.material_tests):
:class:`TestSettings`, :class:`TestResult`, the tests' names, the columns of
their curves and the loading rule's constants. SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grainlink import laws
from grainlink._core import InputError
from grainlink.schema import engine_default
from grainlink.simulation import Simulation

TESTS = ("ucs", "tension", "brazilian", "biaxial")

#: The loading rule: straining the sample by one bond's rupture strain takes
#: this many transits of a compression wave over the sample's height.
#: Measured on lattices (docs/material-tests.md): the half-rate check
#: moves the strengths by less than 2% at 300 (2.5% at 100).
WAVE_TRANSITS = 300.0
#: Points of the curve recorded per wave transit over the height.
POINTS_PER_TRANSIT = 2.0

CURVE_COLUMNS = ["axial_strain", "axial_stress_Pa", "lateral_strain", "volumetric_strain", "lateral_stress_Pa",
                 "platen_displacement_m", "platen_force_N", "cracks_traction", "cracks_shear", "cracks_moment",
                 "kinetic_to_elastic"]


#: The lateral stresses (Pa) of a biaxial test unless given: the function's,
#: the command's and the [test] table's default.
DEFAULT_CONFINING = (1e6, 2e6)

#: The bounds and the meaning (SI unit) of each numeric setting of
#: :class:`TestSettings`: the one declaration, read by ``TestSettings.check``
#: and by the schema of a scenario's ``[test]`` table (scenario.py), whose
#: keys are these names.
BOUNDS: dict[str, tuple[dict[str, Any], str]] = {
    "strain_rate": ({"gt": 0}, "Axial strain rate (1/s); unset: the quasi-static rule (straining by one bond's rupture "
                               "strain takes 300 transits of a wave over the height)."),
    "platen_friction": ({"ge": 0}, "Friction coefficient μ between grains and platens (and side walls); 0: lubricated ends."),
    "grain_friction": ({"ge": 0}, "Friction coefficient μ between grains."),
    "local_damping": ({"ge": 0, "lt": 1}, "Local damping α of the grains' motion (PFC's 0.7 vanishes at equilibrium)."),
    "post_peak_fraction": ({"gt": 0, "lt": 1}, "The test stops once, after a rupture, the stress has fallen below this "
                                               "fraction of its peak."),
    "max_strain": ({"gt": 0, "lt": 1}, "The test stops at this axial strain anyway."),
    "band": ({"gt": 0}, "tension: thickness of the driven end bands (m); unset: 2 largest radii."),
    "servo_gain_fraction": ({"gt": 0, "le": 1}, "biaxial: the part of the side walls' force gap to the target closed each step."),
}
#: The unit of a setting that has one (the others are dimensionless).
UNITS = {"strain_rate": "1/s", "band": "m"}
_WORDS = {"gt": ">", "ge": "≥", "lt": "<", "le": "≤"}


def bounds_words(bounds: dict[str, Any]) -> str:
    """``{"gt": 0, "lt": 1}`` in words: "> 0 and < 1"."""
    return " and ".join(f"{_WORDS[k]} {v:g}" for k, v in bounds.items())


def _within(v: float, bounds: dict[str, Any]) -> bool:
    tests = {"gt": lambda x, b: x > b, "ge": lambda x, b: x >= b, "lt": lambda x, b: x < b, "le": lambda x, b: x <= b}
    return all(tests[k](v, b) for k, b in bounds.items())


@dataclass
class TestSettings:
    """Settings of a material test (SI), each numeric one bounded and
    explained in :data:`BOUNDS`.

    strain_rate: axial strain rate (1/s), None for :func:`quasi_static_strain_rate`;
    platen_friction: μ between grains and platens (0: lubricated ends, a
    uniform stress state); grain_friction: μ between grains (the engine's
    default friction); contact_law: a
    contact law of :mod:`grainlink.laws` (default the elastic–frictional
    ``CundallStrack``, unless the material gives one); local_damping: α of the
    grain motion (0.7, PFC's default: it vanishes at equilibrium);
    post_peak_fraction: the test stops once the stress has fallen below this
    fraction of its peak after a rupture; max_strain: it stops at this axial
    strain anyway; band: thickness (m) of the tension test's driven end bands
    (default 2 largest radii); servo_gain_fraction: the part of
    their force's gap to the target the biaxial test's side walls close
    each step, in (0, 1] (``material_biaxial.side_wall_control``); movie: keep snapshots for a movie; threads: the
    engine's threads (the same bits for any number).
    """

    __test__ = False  # not a pytest class, whatever its name

    strain_rate: float | None = None
    platen_friction: float = 0.0
    grain_friction: float = engine_default("friction.default")
    contact_law: laws.Law | None = None
    local_damping: float = 0.7
    post_peak_fraction: float = 0.8
    max_strain: float = 0.05
    band: float | None = None
    servo_gain_fraction: float = 1.0
    movie: bool = False
    threads: int = 1

    def check(self) -> None:
        """InputError naming the first setting out of its bounds (:data:`BOUNDS`)."""
        for name, (bounds, _) in BOUNDS.items():
            v = getattr(self, name)
            if v is None and name in ("strain_rate", "band"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and _within(v, bounds)):
                raise InputError(f"invalid {name}: got {v!r}, expected a finite number {bounds_words(bounds)}"
                                 + (f" ({UNITS[name]})" if name in UNITS else ""))
        if isinstance(self.threads, bool) or not isinstance(self.threads, int) or self.threads < 1:
            raise InputError(f"invalid threads: got {self.threads!r}, expected a count ≥ 1")


@dataclass
class TestResult:
    """A test's curve (columns of :data:`CURVE_COLUMNS`, each an array), its
    rupture events with their modes, and its summary."""

    __test__ = False

    test: str
    curve: dict[str, Any]
    events: list[Any]
    modes: list[Any]
    summary: dict[str, Any]
    simulation: Simulation | None = None
    snapshots: list[Any] = field(default_factory=list)
    bond_rows: np.ndarray | None = None
    #: biaxial: one TestResult per confinement
    confinements: list[Any] = field(default_factory=list)
