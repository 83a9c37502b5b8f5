"""The virtual doublet laboratory (the paper's Figs. 3–5): two bonded
cylinders, one held, loaded at controlled velocity until rupture, in
traction, compression, shear and torque, or along any proportional path in
(d_n, d_t, γ) to trace the rupture envelope.

Both grains are driven: grain 1 sits at the origin, grain 2 at (2R, 0).
Each step the velocities are set so that the next step reaches the target
kinematics exactly: the centre of grain 2 at distance 2R + d_n in the
direction φ, the grains turned by +γ/2 and −γ/2. With these angles the bond
point stays between the grains and d_t = 2R sin φ cos(γ/2) (Eq. 1), so
φ = asin(d_t / (2R cos(γ/2))): every path is pure, as the paper's jaws make
it (shear with rotations held, torque about the bond point)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from grainlink import _core, laws
from grainlink._core import InputError
from grainlink.materials import BondMaterial
from grainlink.sample import Material, Sample
from grainlink.loop import StopConditions, run_loop
from grainlink.simulation import Simulation

MODES = ("traction", "compression", "shear", "torque")
#: Steps to reach the threshold: the threshold is then found within 1/STEPS of itself.
STEPS_TO_THRESHOLD = 2000


@dataclass
class DoubletResult:
    """A doublet test's curve and what was read off it (SI)."""

    mode: str
    displacement: np.ndarray  #: m (rad for torque)
    force: np.ndarray  #: N (N·m for torque)
    slope: float  #: N/m (N·m/rad for torque)
    threshold: float | None  #: peak load before rupture; None when it did not break
    broken: bool
    dissipated: float  #: energy dissipated in the bond (J): damage plus what it held at rupture
    columns: tuple[str, str] = ("displacement_m", "force_N")
    events: list[Any] = field(default_factory=list)


def doublet_simulation(material: BondMaterial) -> Simulation:
    """Two tangent bonded cylinders of the material, both driven."""
    r = material.radius
    sample = Sample.from_arrays([[0.0, 0.0], [2 * r, 0.0]], [r, r], bonds=[[1, 2]],
                                fixed_translation=[True, True], fixed_rotation=[True, True])
    return Simulation(sample, bond_law=material.bond_law, criterion=material.criterion,
                      materials=[Material("doublet", material.density)], length=material.length)


def _place(sim: Simulation, radius: float, target: tuple[float, float, float]) -> np.ndarray:
    """Sets the driven velocities so that the next step reaches (d_n, d_t, γ);
    returns the bond's normal n there."""
    dn, dt_, gamma = target
    c = np.cos(0.5 * gamma)
    ratio = dt_ / (2 * radius * c)
    if not -1 < ratio < 1:
        raise InputError(f"invalid doublet path: d_t = {dt_} m is beyond what a pure path allows (2R cos(γ/2))")
    phi = np.arcsin(ratio)
    centre = (2 * radius + dn) * np.array([np.cos(phi), np.sin(phi)])
    step = sim.dt
    pos, ang = sim.positions, sim.angles
    sim.set_grain_velocity(1, (0.0, 0.0), (0.5 * gamma - ang[0]) / step)
    sim.set_grain_velocity(2, tuple((centre - pos[1]) / step), (-0.5 * gamma - ang[1]) / step)
    return np.array([np.cos(phi), np.sin(phi)])


def _reading(sim: Simulation, mode: str, direction: np.ndarray) -> float:
    """What the testing machine measures: the load it applies on grain 2 along
    the loading direction (for torque, the moment on the pair)."""
    f, t = sim.forces, sim.torques
    if mode == "torque":
        return float(0.5 * (t[1] - t[0]))
    return float(-f[1] @ direction)


def _scales(material: BondMaterial) -> dict[str, Any]:
    """Displacement at each pure threshold (m, m, m, rad) for the step size:
    the criterion's pure strength over the bond law's stiffness, both from
    the engine's laws (compression: the tensile strength over the
    compressive stiffness, since it does not break)."""
    k = laws.elastic_stiffness(material.bond_law)
    tension, shear, moment = laws.pure_strengths(material.criterion)
    return {
        "traction": tension / k["tensile"],
        "compression": tension / k["compressive"],
        "shear": shear / k["shear"],
        "torque": moment / k["rotational"],
    }


def fit_slope(x: np.ndarray, y: np.ndarray, low: float = 0.1, high: float = 0.9) -> float:
    """Slope of the loading branch: least squares through the origin-free line
    over the points before the peak with load between ``low`` and ``high``
    times the peak load."""
    ip = int(np.argmax(y))
    sel = (np.arange(len(y)) <= ip) & (y >= low * y[ip]) & (y <= high * y[ip])
    if sel.sum() < 2:
        return float("nan")
    return float(np.polyfit(x[sel], y[sel], 1)[0])


def doublet(mode: str, material: BondMaterial | None = None, max_displacement: float | None = None,
            steps_to_threshold: int = STEPS_TO_THRESHOLD) -> DoubletResult:
    """Runs one doublet test until rupture (compression: up to
    ``max_displacement``, default 5 × the traction threshold's force in
    compression, since it does not break). A softening bond runs on until it
    is fully damaged."""
    if mode not in MODES:
        raise InputError(f"invalid mode: got {mode!r}, expected one of {', '.join(MODES)}")
    if max_displacement is not None and not (isinstance(max_displacement, (int, float)) and 0 < max_displacement < float("inf")):
        unit = "rad" if mode == "torque" else "m"
        raise InputError(f"invalid max_displacement (--max-displacement): got {max_displacement!r}, expected a finite displacement > 0 ({unit})")
    material = material or BondMaterial()
    sim = doublet_simulation(material)
    scale = _scales(material)[mode]
    du = scale / steps_to_threshold
    if mode == "compression":
        limit = max_displacement if max_displacement is not None else 5 * scale
    else:
        limit = max_displacement if max_displacement is not None else 200 * scale
    targets = {"traction": (1.0, 0.0, 0.0), "compression": (-1.0, 0.0, 0.0), "shear": (0.0, 1.0, 0.0), "torque": (0.0, 0.0, 1.0)}
    xs, ys = [0.0], [0.0]
    at: dict[str, Any] = {"k": 0, "after_rupture": 0, "direction": None}

    def place(sim: Simulation) -> None:
        at["k"] += 1
        n = _place(sim, material.radius, tuple(at["k"] * du * c for c in targets[mode]))
        # Loading direction at the target: n for traction, −n for compression, t for shear.
        at["direction"] = {"traction": n, "compression": -n, "shear": np.array([-n[1], n[0]]), "torque": n}[mode]

    def record(sim: Simulation) -> None:
        xs.append(at["k"] * du)
        ys.append(_reading(sim, mode, at["direction"]))

    def done(sim: Simulation) -> bool:
        # To the rupture, then one step more: the load drops (or, softening, to full damage).
        if at["k"] * du >= limit:
            return True
        at["after_rupture"] += sim.broken_bonds > 0
        return bool(at["after_rupture"] >= 2)

    run_loop(sim, StopConditions(until=done), record, before_chunk=place)
    x, y = np.array(xs), np.array(ys)
    broken = sim.broken_bonds > 0
    e = sim.energy()
    return DoubletResult(
        mode=mode,
        displacement=x,
        force=y,
        slope=fit_slope(x, y),
        threshold=float(y.max()) if broken else None,
        broken=broken,
        dissipated=e.bond_damage + e.held_by_broken_bonds,
        columns=("rotation_rad", "moment_Nm") if mode == "torque" else ("displacement_m", "force_N"),
        events=sim.events,
    )


def evaluate_criterion(criterion: laws.Law, loads: np.ndarray) -> np.ndarray:
    """The engine's own criterion on (K, 3) loads: columns term 1, 2, 3, ζ, load factor s."""
    return _core.evaluate_criterion(json.dumps(criterion.to_dict()), np.ascontiguousarray(loads, dtype=np.float64).reshape(-1, 3))


def proportional_path(direction: ArrayLike, material: BondMaterial | None = None, steps_to_threshold: int = 1000,
                      max_factor: float = 20.0) -> np.ndarray | None:
    """Loads the doublet along d = u · direction (direction in units of the
    pure threshold displacements, (d_n, d_t, γ) / (δ_n, δ_t, γ_r)), until
    rupture. Returns the loads (f_n, f_t, M) at rupture, or None when the
    path reached ``max_factor`` times the threshold scale unbroken."""
    material = material or BondMaterial()
    s = _scales(material)
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    scale = np.array([s["traction"] if d[0] >= 0 else s["compression"], s["shear"], s["torque"]])
    sim = doublet_simulation(material)

    def place(sim: Simulation) -> None:
        _place(sim, material.radius, tuple(d * scale * (sim.step + 1) / steps_to_threshold))

    stops = StopConditions(until=lambda sim: sim.broken_bonds > 0, max_steps=int(max_factor * steps_to_threshold))
    if run_loop(sim, stops, before_chunk=place) == "until":
        ev = sim.events[0]
        return np.array([ev.normal_force, ev.tangential_force, ev.moment])
    return None


def envelope(material: BondMaterial | None = None, per_section: int = 36, spatial: int = 64,
             steps_to_threshold: int = 1000) -> tuple[np.ndarray, list[str]]:
    """Rupture loads along proportional paths: ``per_section`` directions in
    each of the three sections (γ = 0, d_t = 0, d_n = 0) and ``spatial``
    directions spread over the sphere. Returns (points (K, 3), section labels)."""
    material = material or BondMaterial()
    dirs: list[tuple[float, float, float]] = []
    labels: list[str] = []
    for a in np.linspace(0, 2 * np.pi, per_section, endpoint=False):
        c, s = np.cos(a), np.sin(a)
        for label, v in (("ft_fn", (c, s, 0.0)), ("m_fn", (c, 0.0, s)), ("ft_m", (0.0, c, s))):
            dirs.append(v)
            labels.append(label)
    golden = np.pi * (3 - np.sqrt(5))
    for k in range(spatial):
        z = 1 - 2 * (k + 0.5) / spatial
        r = np.sqrt(1 - z * z)
        dirs.append((z, r * np.cos(golden * k), r * np.sin(golden * k)))
        labels.append("spatial")
    points: list[np.ndarray] = []
    kept: list[str] = []
    for v, label in zip(dirs, labels):
        p = proportional_path(v, material, steps_to_threshold)
        if p is not None:
            points.append(p)
            kept.append(label)
    return np.array(points).reshape(-1, 3), kept
