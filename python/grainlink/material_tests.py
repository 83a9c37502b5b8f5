"""The standard material tests on a bonded sample (docs/material-tests-runs.md):
``ucs`` (unconfined compression between rigid platens), ``tension`` (direct
tension by the grains of two end bands), ``brazilian`` (diametral compression
of a disc) and ``biaxial`` (axial compression under a lateral stress held by
servo-controlled side walls, with the Mohr–Coulomb fit of the peaks).

Every test is strain-controlled and quasi-static by construction: unless a
strain rate is given, it is chosen from the sample's height and the bonds'
wave speed (:func:`quasi_static_strain_rate`). Each runs through
:class:`~grainlink.simulation.Simulation` in chunks of steps, by the one
driver :func:`_drive` shared by the four tests, and gives a :class:`TestResult`
(the curve, the rupture events, the summary); :mod:`grainlink.material_outputs`
writes them. SI units throughout; stresses are forces over (width × L), L the
cylinders' out-of-plane length; strains are positive in the loading sense
(shortening in compression, lengthening in tension).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, NoReturn, Sequence

import numpy as np

from grainlink import laws
from grainlink._core import InputError, SimulationError
from grainlink.compression import STEEL, initial_stiffness
from grainlink.materials import BondMaterial
from grainlink.plots import TERM_NAMES, dominant_term
from grainlink.sample import Material, Platen, Sample
from grainlink.simulation import Simulation

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from grainlink.simulation import BondBroken

#: A row of a test's curve, by column; the stop rule of a run (row, peak) -> reason or None.
Row = dict[str, Any]
Stop = Callable[[Row, float], str | None]

TESTS = ("ucs", "tension", "brazilian", "biaxial")

#: The loading rule: straining the sample by one bond's rupture strain takes
#: this many transits of a compression wave over the sample's height.
#: Measured on lattices (docs/material-tests-runs.md): the half-rate check
#: moves the strengths by less than 2% at 300 (2.5% at 100).
WAVE_TRANSITS = 300.0
#: Points of the curve recorded per wave transit over the height.
POINTS_PER_TRANSIT = 2.0
#: Gain of the biaxial side walls' outer integral loop (per chunk, see _platen_test).
SERVO_INTEGRAL = 0.5
#: Thickness of the end bands of the tension test, in largest radii.
BAND_RADII = 2.0
#: A grain is on the left (right) edge of a sample when its leftmost
#: (rightmost) point is within this fraction of the largest radius of the
#: sample's extent: the grains whose motion gives the lateral strain.
EDGE_FRACTION = 0.5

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
        def bad(name: str, v: Any, expected: str) -> NoReturn:
            raise InputError(f"invalid {name}: got {v!r}, expected {expected}")

        def number(v: Any) -> bool:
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
    curve: dict[str, Any]
    events: list[Any]
    modes: list[Any]
    summary: dict[str, Any]
    simulation: Simulation | None = None
    snapshots: list[Any] = field(default_factory=list)
    bond_rows: np.ndarray | None = None
    #: biaxial: one TestResult per confinement
    confinements: list[Any] = field(default_factory=list)


# -- the sample's geometry and the loading rate --------------------------------------
@dataclass(frozen=True)
class Geometry:
    """Extent of a sample (m): the bounding box of its discs; L the length."""

    xmin: float
    xmax: float
    ymin: float
    ymax: float
    length: float
    r_max: float
    r_mean: float

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin

    @classmethod
    def of(cls, sample: Sample, length: float) -> "Geometry":
        p, r = sample.positions, sample.radii
        return cls(float(np.min(p[:, 0] - r)), float(np.max(p[:, 0] + r)), float(np.min(p[:, 1] - r)),
                   float(np.max(p[:, 1] + r)), float(length), float(r.max()), float(r.mean()))

    def to_dict(self) -> dict[str, Any]:
        return {"width_m": self.width, "height_m": self.height, "length_m": self.length,
                "largest_radius_m": self.r_max, "mean_radius_m": self.r_mean}


def _param(law: laws.Law, *names: str) -> float:
    d = law.to_dict()
    for n in names:
        if n in d:
            return float(d[n])
    raise InputError(f"invalid {law.family}: {law.type} has none of {', '.join(names)}, which the material tests need")


def wave_speed(material: BondMaterial, geometry: Geometry, stiffness: float) -> float:
    """Speed (m/s) of a wave along a chain of bonded discs of the mean radius
    R̄: c = 2R̄ √(Ψ/m̄), m̄ = ρπR̄²L (MODEL.md §1), Ψ the bond's normal
    stiffness (N/m): the long-wave limit of the chain's dispersion relation."""
    m = material.density * math.pi * geometry.r_mean**2 * geometry.length
    return 2.0 * geometry.r_mean * math.sqrt(stiffness / m)


def quasi_static_strain_rate(material: BondMaterial, geometry: Geometry, test: str) -> float:
    """The default strain rate (1/s): straining by one bond's traction
    rupture strain ε_r = f_n^r / (Ψ_n^t · 2R̄) takes :data:`WAVE_TRANSITS`
    transits of a wave over the loaded length H (the height; the diameter of
    a Brazilian disc), ε̇ = ε_r c / (N H), c the wave speed of the stiffness
    the test mostly loads (compression; traction for the tension test)."""
    tensile = _param(material.bond_law, "tensile_stiffness")
    stiff = tensile if test == "tension" else _param(material.bond_law, "compressive_stiffness", "tensile_stiffness")
    strength = _param(material.criterion, "tensile_strength")
    eps_r = strength / (tensile * 2.0 * geometry.r_mean)
    c = wave_speed(material, geometry, stiff)
    return eps_r * c / (WAVE_TRANSITS * geometry.height)


def inertial_number(strain_rate: float, geometry: Geometry, density: float, stress: float) -> float:
    """Inertial number I = ε̇ d̄ √(ρ/σ) (GDR MiDi 2004), d̄ the mean diameter,
    σ the peak stress magnitude: I < 1e-3 is the quasi-static regime."""
    return float(strain_rate * 2.0 * geometry.r_mean * math.sqrt(density / abs(stress))) if stress else float("nan")


def crack_mode(event: BondBroken) -> str:
    """The mode of a broken bond: the term of the rupture criterion that was
    largest at rupture (paraboloid, MODEL.md Eq. 5: f_n/f_n^r for
    ``traction``, (f_t/f_t^r)² for ``shear``, (M/M^r)² for ``moment``)."""
    return dominant_term(event.terms)


def mohr_coulomb(sigma3: ArrayLike, sigma1: ArrayLike) -> dict[str, Any]:
    """Cohesion c (Pa) and friction angle φ (deg) of the Mohr–Coulomb line
    through peak stresses (σ3, σ1), compression positive: a least-squares
    line σ1 = a σ3 + b, a = (1 + sin φ)/(1 − sin φ), b = 2c cos φ/(1 − sin φ)."""
    s3, s1 = np.asarray(sigma3, float), np.asarray(sigma1, float)
    if len(np.unique(s3)) < 2:
        return {"cohesion_Pa": None, "friction_angle_deg": None}
    a, b = np.polyfit(s3, s1, 1)
    sin_phi = (a - 1.0) / (a + 1.0)
    if not -1 < sin_phi < 1:
        return {"cohesion_Pa": None, "friction_angle_deg": None}
    phi = math.asin(sin_phi)
    return {"cohesion_Pa": float(b * (1 - sin_phi) / (2 * math.cos(phi))), "friction_angle_deg": math.degrees(phi)}


def edge_grains(sample: Sample) -> tuple[np.ndarray, np.ndarray]:
    """Rows of the grains on the sample's left and right edges (see
    :data:`EDGE_FRACTION`): the lateral strain is the change of the distance
    between their mean abscissae."""
    p, r = sample.positions, sample.radii
    tol = EDGE_FRACTION * float(r.max())
    left = np.flatnonzero(p[:, 0] - r <= float(np.min(p[:, 0] - r)) + tol)
    right = np.flatnonzero(p[:, 0] + r >= float(np.max(p[:, 0] + r)) - tol)
    return left, right


def lateral_strain_of(u_x: np.ndarray, left: np.ndarray, right: np.ndarray, width: float) -> float:
    """Widening of the sample (its edges' mean displacements, m) over its width."""
    return float((np.mean(u_x[right]) - np.mean(u_x[left])) / width)


def elastic_constants(curve: dict[str, Any], strength: np.ndarray, peak_index: int) -> dict[str, Any]:
    """Young's modulus, the tangent of the stress–strain curve at 50% of the
    peak (ISRM): the least-squares slope of ``strength`` (the axial stress;
    the deviator σ1 − σ3 for biaxial) against the axial strain over the points
    before the peak where it lies within 40–60% of its peak; Poisson's ratio
    ν = −dε_lat/dε_ax over the same points."""
    s, e, lat = np.asarray(strength), curve["axial_strain"], curve["lateral_strain"]
    peak = s[peak_index]
    sel = (np.arange(len(s)) <= peak_index) & (s >= 0.4 * peak) & (s <= 0.6 * peak)
    if sel.sum() < 3 or not peak > 0:
        return {"youngs_modulus_Pa": None, "poisson_ratio": None}
    E = float(np.polyfit(e[sel], s[sel], 1)[0])
    nu = float(-np.polyfit(e[sel], lat[sel], 1)[0]) if np.all(np.isfinite(lat[sel])) else None
    return {"youngs_modulus_Pa": E, "poisson_ratio": nu}


# -- the one driver ----------------------------------------------------------------------
def _drive(sim: Simulation, chunk: int, measure: Callable[[Simulation], Row], stop: Stop, before: Callable[[Simulation], None] | None = None,
           snapshots: list[Any] | None = None, snapshot: Callable[[Simulation, Row], dict[str, Any]] | None = None) -> tuple[list[Any], str]:
    """Runs ``sim`` in chunks of ``chunk`` steps: ``before(sim)`` before each
    chunk (the servo targets), ``measure(sim)`` after it (a row of the curve,
    with ``_strength``, the quantity whose peak is the test's strength), until
    ``stop(row, peak)`` gives a reason. Returns the rows and the reason; a
    divergence raises SimulationError with ``.rows``."""
    rows = [measure(sim)]
    peak = rows[0]["_strength"]
    stride = 1
    if snapshots is not None:
        assert snapshot is not None  # given with snapshots
        snapshots.append(snapshot(sim, rows[0]))
    while True:
        if before is not None:
            before(sim)
        try:
            sim.run(chunk)
        except SimulationError as e:
            setattr(e, "rows", rows)  # the curve so far rides on the engine's exception
            setattr(e, "simulation", sim)
            raise
        row = measure(sim)
        rows.append(row)
        peak = max(peak, row["_strength"])
        reason = stop(row, peak)
        if snapshots is not None and (len(rows) % stride == 0 or reason):
            assert snapshot is not None  # given with snapshots
            snapshots.append(snapshot(sim, row))
            if len(snapshots) > 300:  # keep about 150 frames whatever the length
                del snapshots[1::2]
                stride *= 2
        if reason:
            return rows, reason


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


def _platens(geometry: Geometry, speed: float) -> list[Platen]:
    """Lower platen fixed (index 0), upper one moving down at ``speed`` (1)."""
    return [Platen(point=(0.0, geometry.ymin), normal=(0.0, 1.0), material=1),
            Platen(point=(0.0, geometry.ymax), normal=(0.0, -1.0), velocity=(0.0, -speed), material=1)]


def _platen_test(test: str, sample: Sample, material: BondMaterial, settings: TestSettings, geometry: Geometry, rate: float,
                 confining: float | None = None) -> tuple[Simulation, list[Row], str, list[dict[str, Any]] | None, dict[str, Any]]:
    """ucs, brazilian and one confinement of biaxial: compression between the
    platens; with ``confining`` (Pa) two side walls servo-controlled on it."""
    H, W, L = geometry.height, geometry.width, geometry.length
    speed = rate * H
    platens = _platens(geometry, speed)
    if confining is not None:
        probe = _simulation(sample, material, settings, geometry, platens)
        gain, max_speed = _servo(sample, material, settings, probe.dt, speed)
        control = {"type": "force", "target": confining * H * L, "gain": gain, "max_speed": max_speed}
        platens += [Platen(point=(geometry.xmin, 0.0), normal=(1.0, 0.0), material=1, control=dict(control)),
                    Platen(point=(geometry.xmax, 0.0), normal=(-1.0, 0.0), material=1, control=dict(control))]
    sim = _simulation(sample, material, settings, geometry, platens)
    left, right = edge_grains(sample)
    ref = sample.positions
    cracks = _Cracks()
    origin = {"travel": 0.0, "lateral": 0.0}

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

    bias = [0.0, 0.0]

    def before(s: Simulation) -> None:
        # The engine's servo is proportional: a wall following the sample's
        # lateral expansion at v lags its target by v/g. An outer integral
        # loop, once a chunk, moves each wall's target by half its last
        # error: the lateral stress settles on the confining one.
        if confining is not None:
            h = H + float(s.platen_displacements[1, 1])
            target = confining * h * L
            forces = s.platen_normal_forces
            for k in (0, 1):
                bias[k] += SERVO_INTEGRAL * (target - float(forces[2 + k]))
                s.set_platen_target(2 + k, target + bias[k])

    chunk = _chunk(sim, material, geometry, test)
    consolidation = None
    if confining is not None and confining > 0:
        # The isotropic state first: the upper platen comes down at the test's
        # speed until the axial stress reaches the confining one; the strains
        # are counted from there.
        rows, _ = _drive(sim, chunk, measure, lambda row, peak: "isotropic" if row["axial_stress_Pa"] >= confining
                         else ("strain limit" if row["axial_strain"] >= settings.max_strain else None), before)
        last = rows[-1]
        origin["travel"], origin["lateral"] = last["platen_displacement_m"], last["lateral_strain"]
        consolidation = {"steps": int(sim.step), "axial_stress_Pa": last["axial_stress_Pa"],
                         "lateral_stress_Pa": last["lateral_stress_Pa"], "travel_m": origin["travel"]}
    snaps: list[dict[str, Any]] | None = [] if settings.movie else None
    rows, reason = _drive(sim, chunk, measure, _post_peak(settings), before, snaps, _snapshot)
    return sim, rows, reason, snaps, {"chunk_steps": chunk, "consolidation": consolidation}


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


def brazilian_stress(force: float, diameter: float, length: float) -> float:
    """Indirect tensile stress of a disc under diametral force F (N):
    σ_t = 2F/(π D L) (ISRM 1978), D the diameter and L the length (m)."""
    return 2.0 * force / (math.pi * diameter * length)


def _servo(sample: Sample, material: BondMaterial, settings: TestSettings, dt: float, speed: float) -> tuple[float, float]:
    """Gain (m/s per N) and largest speed (m/s) of the side walls' servo. A
    wall moving at v = g (F_target − F) changes its force by at most
    k_n n v dt in a step, n the grains on its side and k_n the contact's
    normal stiffness: g = fraction / (k_n n dt) makes the force approach its
    target without overshoot, by at most that fraction of the gap a step
    (PFC's servo rule). The default fraction 1 is that bound for a wall on
    fixed grains; the grains give way (the sample is in series with the
    contacts), so the loop's true gain is lower. Measured on a 1 003-disc
    lattice at σ3 = 1 MPa: 1.3% largest lateral error before the first crack
    at fraction 1, 2.0% at 0.5, no ringing of the axial stress (0.005 MPa).
    The largest speed: ten times the axial platen's."""
    contact = settings.contact_law or material.contact_law or laws.CundallStrack()
    kn = _param(contact, "normal_stiffness", "stiffness")
    left, right = edge_grains(sample)
    n = max(len(left), len(right), 1)
    return settings.servo_gain_fraction / (kn * n * dt), 10.0 * speed


def _tension(sample: Sample, material: BondMaterial, settings: TestSettings, geometry: Geometry,
             rate: float) -> tuple[Simulation, list[Row], str, list[dict[str, Any]] | None, dict[str, Any]]:
    """Direct tension: the grains whose centres lie within the band of the top
    (bottom) of the sample are driven up (down) at half the speed each,
    translation and rotation prescribed; the rest is free, no platens. The
    force is the mean of the two bands' reactions."""
    H, W, L = geometry.height, geometry.width, geometry.length
    band = settings.band if settings.band is not None else BAND_RADII * geometry.r_max
    p = sample.positions
    top = np.flatnonzero(p[:, 1] > geometry.ymax - band)
    bottom = np.flatnonzero(p[:, 1] < geometry.ymin + band)
    if len(top) == 0 or len(bottom) == 0 or np.intersect1d(top, bottom).size or len(top) + len(bottom) >= len(sample):
        raise InputError(f"invalid band: got {band:.6g} m, which leaves no free grain between the end bands or no grain "
                         f"in one (sample height {H:.6g} m); expected a thickness below half the height holding grains")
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


# -- the tests -----------------------------------------------------------------------------
def _bond_rows(sim: Simulation) -> np.ndarray:
    row = {int(g): k for k, g in enumerate(sim.ids)}
    return np.array([(row[int(a)], row[int(b)]) for a, b in sim.bond_grains], dtype=int).reshape(-1, 2)


def _run(test: str, sample: Sample, material: BondMaterial | None, settings: TestSettings | None, length: float | None,
         confining: float | None = None) -> TestResult:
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
    rate = settings.strain_rate if settings.strain_rate is not None else quasi_static_strain_rate(material, geometry, test)
    started = time.perf_counter()
    diverged = None
    try:
        if test == "tension":
            sim, rows, reason, snaps, extra = _tension(sample, material, settings, geometry, rate)
        else:
            sim, rows, reason, snaps, extra = _platen_test(test, sample, material, settings, geometry, rate, confining)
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
            confining: float | Iterable[float] = (1e6, 2e6), length: float | None = None, check_rate: bool = False) -> TestResult:
    """Axial compression at ε̇ under each lateral stress of ``confining``
    (Pa, compression positive), held by two servo-controlled frictionless
    side walls; the Mohr–Coulomb fit of the peaks (≥ 2 confinements) gives
    the cohesion and the friction angle. One result per confinement in
    ``confinements``."""
    values = list(confining) if np.iterable(confining) and isinstance(confining, Iterable) else [confining]
    if not values:
        raise InputError("invalid confining: got no value, expected at least one lateral stress ≥ 0 (Pa)")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v >= 0):
            raise InputError(f"invalid confining: got {v!r}, expected a finite lateral stress ≥ 0 (Pa)")
    if len(set(values)) != len(values):
        raise InputError(f"invalid confining: got {values}, expected each lateral stress once")
    def at(c: float) -> Callable[[TestSettings], TestResult]:
        return lambda s: _run("biaxial", sample, material, s, length, float(c))

    results = [_with_rate_check("biaxial", at(c), settings, check_rate) for c in values]
    s3 = [r.summary["lateral_stress_at_peak_Pa"] for r in results]
    s1 = [r.summary["peak_stress_Pa"] for r in results]
    fit = mohr_coulomb(s3, s1)
    summary = {"test": "biaxial", **fit,
               "peaks": [{"confining_stress_Pa": r.summary["confining_stress_Pa"], "lateral_stress_Pa": a,
                          "axial_stress_Pa": b, "peak_deviator_Pa": r.summary["peak_deviator_Pa"]}
                         for r, a, b in zip(results, s3, s1)],
               "sample": results[0].summary["sample"], "grains": results[0].summary["grains"],
               "bonds": results[0].summary["bonds"], "settings": results[0].summary["settings"],
               "wall_time_s": sum(r.summary["wall_time_s"] for r in results)}
    return TestResult("biaxial", {}, [], [], summary, None, confinements=results)


# -- samples from the command line -------------------------------------------------------
def load_sample(path: str | Path) -> tuple[Sample, float | None]:
    """A sample from ``--sample``: a TOML file holding a ``[sample]`` table
    (any generator of the scenario files, built by their validation; a
    ``[scenario]`` table gives the seed) or a folder holding ``grains.csv``
    (and ``bonds.csv``; bonds at contacts without it). Returns the sample and
    the length L (m) the file sets, None when it leaves it unset."""

    from grainlink.inputs import read_toml
    from grainlink.scenario import Scenario

    path = Path(path)
    if path.is_dir():
        from grainlink.genesis import load_sample as load_folder

        sample = load_folder(path)  # a folder of `grainlink sample`: its sample.json sets L and the tolerances
        length = (getattr(sample, "report", None) or {}).get("length_m")
        return sample, (float(length) if isinstance(length, (int, float)) else None)
    data = read_toml(path, "sample file")
    if not isinstance(data.get("sample"), dict):
        raise InputError(f"invalid sample file {path}: no [sample] table, expected one with the keys of a scenario's "
                         "(docs/scenario.md)")
    scenario = Scenario.from_dict({k: data[k] for k in ("scenario", "sample") if k in data}, path.parent, str(path))
    return scenario.sample, (scenario.model.sample.length if "length" in data["sample"] else None)


# -- the [test] table of a scenario file -----------------------------------------------------
def _test_section_model() -> type[Any]:
    """The pydantic model of a ``[test]`` table (built on first use: pydantic
    is not needed by the tests' Python API)."""
    from typing import Annotated, Literal, Optional

    from pydantic import BaseModel, ConfigDict, Field

    class TestSection(BaseModel):
        """The material test a scenario file runs on its ``[sample]``: the
        keys are the command's flags and TestSettings' fields (SI)."""

        __test__ = False
        model_config = ConfigDict(extra="forbid", validate_default=True, strict=True, allow_inf_nan=False)
        type: Literal["ucs", "tension", "brazilian", "biaxial"] = Field(description="The test.")
        confining: Annotated[list[Annotated[float, Field(ge=0)]], Field(min_length=1)] = Field(
            default_factory=lambda: [1e6, 2e6], description="biaxial: lateral stresses (Pa, compression positive).")
        strain_rate: Optional[Annotated[float, Field(gt=0)]] = Field(None, description="Axial strain rate (1/s); default the quasi-static rule.")
        platen_friction: float = Field(0.0, ge=0, description="μ between grains and platens.")
        grain_friction: float = Field(0.3, ge=0, description="μ between grains.")
        local_damping: float = Field(0.7, ge=0, lt=1, description="Local damping α.")
        post_peak_fraction: float = Field(0.8, gt=0, lt=1, description="Stop below this fraction of the peak after a rupture.")
        max_strain: float = Field(0.05, gt=0, lt=1, description="Stop at this axial strain.")
        band: Optional[Annotated[float, Field(gt=0)]] = Field(None, description="tension: end band thickness (m); default 2 largest radii.")
        check_rate: bool = Field(False, description="Run again at half the rate and report the change of the strength.")
        movie: bool = Field(False, description="Keep snapshots for a movie.")

    return TestSection


def parse_test_table(table: dict[str, Any]) -> Any:
    """A validated ``[test]`` table; errors name the dotted key (``test.strain_rate``),
    the value and what was expected."""
    from pydantic import ValidationError

    if not isinstance(table, dict):
        raise InputError(f"invalid scenario key test: got {table!r}, expected a table")
    try:
        return _test_section_model().model_validate(table)
    except ValidationError as e:
        err = e.errors()[0]
        key = ".".join(["test", *(str(p) for p in err["loc"])])
        if err["type"] == "extra_forbidden":
            names = ", ".join(_test_section_model().model_fields)
            raise InputError(f"invalid scenario key {key}: unknown key (expected one of {names})") from None
        shown = "nothing" if err["type"] == "missing" else repr(err.get("input"))
        expected = "a value (the key is required)" if err["type"] == "missing" else err["msg"].removeprefix("Input should be ")
        raise InputError(f"invalid scenario key {key}: got {shown}, expected {expected}") from None


def run_section(table: dict[str, Any], sample: Sample, material: BondMaterial | None = None, length: float | None = None) -> TestResult:
    """Runs the test of a ``[test]`` table (see :func:`parse_test_table`) on ``sample``."""
    t = parse_test_table(table)
    settings = TestSettings(strain_rate=t.strain_rate, platen_friction=t.platen_friction, grain_friction=t.grain_friction,
                            local_damping=t.local_damping, post_peak_fraction=t.post_peak_fraction, max_strain=t.max_strain,
                            band=t.band, movie=t.movie)
    run = {"ucs": ucs, "tension": tension, "brazilian": brazilian, "biaxial": biaxial}[t.type]
    kw = {"confining": t.confining} if t.type == "biaxial" else {}
    return run(sample, material, settings, length=length, check_rate=t.check_rate, **kw)
