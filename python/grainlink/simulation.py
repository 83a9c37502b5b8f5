"""The Simulation: owns the engine, exposes its state as numpy arrays."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from grainlink import _core, laws
from grainlink._core import InputError
from grainlink.sample import Material, Platen, Sample
from grainlink.schema import engine_default, record_class


if TYPE_CHECKING:
    # What record_class makes from the engine's schema, declared for type
    # checkers (python/tests/test_typing.py checks the fields against it).
    @dataclasses.dataclass(frozen=True)
    class BondBroken:
        time: float
        step: int
        bond_id: int
        grain_i: int
        grain_j: int
        position: tuple[float, float]
        normal_force: float
        tangential_force: float
        moment: float
        terms: tuple[float, ...]
        zeta: float
        energy: float

        @classmethod
        def from_json(cls, d: dict[str, Any]) -> BondBroken: ...

    @dataclasses.dataclass(frozen=True)
    class Energy:
        kinetic: float
        elastic_bonds: float
        elastic_contacts: float
        gravity: float
        friction: float
        damping: float
        bond_damage: float
        held_by_broken_bonds: float
        rupture: float
        external_work: float
        bond_work: float
        balance_error: float

        @classmethod
        def from_json(cls, d: dict[str, Any]) -> Energy: ...

else:
    #: A rupture event (MODEL.md §4), its fields those of the engine's
    #: ``events::BondBroken`` (crates/grainlink/src/events.rs).
    BondBroken = record_class("BondBroken", "BondBroken", "A rupture event (MODEL.md §4), emitted by the engine's rupture pass.")
    #: Every energy of the system (J) and the balance error, the fields of the
    #: engine's ``energy::EnergyReport`` (crates/grainlink/src/energy.rs).
    Energy = record_class("Energy", "EnergyReport", "Every energy of the system (J) and the balance error.")


def _non_finite(x: Any, key: str = "") -> tuple[str, float] | None:
    """The dotted key and value of the first NaN or infinity in ``x``."""
    if isinstance(x, float) and not math.isfinite(x):
        return key, x
    items = x.items() if isinstance(x, dict) else enumerate(x) if isinstance(x, (list, tuple)) else ()
    for k, v in items:
        found = _non_finite(v, f"{key}.{k}" if key else str(k))
        if found:
            return found
    return None


def _config_json(config: dict[str, Any]) -> str:
    """The engine's config as JSON, which has no NaN or infinity: one is
    refused here, naming its key (``local_damping``, ``gravity.1``)."""
    found = _non_finite(config)
    if found:
        raise InputError(f"invalid {found[0]}: got {found[1]}, expected a finite number")
    return json.dumps(config, allow_nan=False)


class Simulation:
    """A bonded granular sample between optional platens.

    Parameters (SI), named as in the engine's config (crates/grainlink/src/config.rs,
    docs/scenario.md), each defaulting to the engine's default (None: the same):
    ``sample``; ``bond_law``, ``criterion``, ``contact_law``: objects of
    :mod:`grainlink.laws` (defaults: the paper's); ``materials``: list of
    :class:`Material` (or dicts ``{"name", "density"}``), density in kg/m³
    (default one :class:`Material`); ``friction``: μ for every pair of
    materials, or a dict ``{(a, b): μ}`` over a ``"default"``; ``platens``:
    list of :class:`Platen`; ``length``: out-of-plane length L of the
    cylinders (m); ``dt`` (s) or ``dt_fraction`` of the stable step;
    ``local_damping`` α in [0, 1); ``gravity`` (m/s²); ``max_energy_error``:
    the run stops (SimulationError) when the energy balance error exceeds
    this fraction of the energy in play (0 is off); ``skin_fraction`` and
    ``sort_interval`` (the speed only, never the results); ``threads`` (0:
    one per core; the same bits for any number). ``grainlink.schema.engine_doc(key)``
    has each one's doc and unit.
    """

    def __init__(
        self,
        sample: Sample | None,
        *,
        bond_law: laws.Law | None = None,
        criterion: laws.Law | None = None,
        contact_law: laws.Law | None = None,
        materials: Sequence[Material | dict[str, Any]] | None = None,
        friction: float | dict[Any, float] | None = engine_default("friction.default"),
        platens: Sequence[Platen] = (),
        length: float | None = engine_default("length"),
        dt: float | None = None,
        dt_fraction: float | None = engine_default("dt_fraction"),
        local_damping: float | None = engine_default("local_damping"),
        gravity: Sequence[float] | None = tuple(engine_default("gravity")),
        max_energy_error: float | None = engine_default("max_energy_error"),
        skin_fraction: float | None = engine_default("skin_fraction"),
        sort_interval: int | None = engine_default("sort_interval"),
        threads: int = 1,
        _engine: _core.Engine | None = None,
    ) -> None:
        #: The sample built from (None for an engine restored without one).
        self.sample = sample
        self.platens = list(platens)
        self._events: list[BondBroken] = []
        if _engine is not None:
            self._engine = _engine
            return
        if sample is None:
            raise InputError("invalid sample: got None, expected a grainlink.Sample")
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 0:
            raise InputError(f"invalid threads: got {threads!r}, expected an integer ≥ 1 (0: one per core)")
        config: dict[str, Any] = {"dt": dt}
        # None: the engine's default (its schema is the one declaration).
        for key, value in (("length", length), ("dt_fraction", dt_fraction), ("local_damping", local_damping),
                           ("gravity", None if gravity is None else list(gravity)), ("max_energy_error", max_energy_error),
                           ("skin_fraction", skin_fraction), ("sort_interval", sort_interval)):
            if value is not None:
                config[key] = value
        if materials is not None:
            config["materials"] = [m.to_dict() if isinstance(m, Material) else dict(m) for m in materials]
        for family, law in (("bond_law", bond_law), ("criterion", criterion), ("contact_law", contact_law)):
            if law is not None:
                if not isinstance(law, laws.Law) or law.family != family:
                    raise InputError(f"invalid {family}: got {law!r}, expected one of {[c.__name__ for c in laws.by_family(family)]}")
                config[family] = law.to_dict()
        if isinstance(friction, dict):
            pairs = [{"materials": [int(k[0]), int(k[1])], "coefficient": float(mu)} for k, mu in friction.items() if k != "default"]
            config["friction"] = {"default": float(friction.get("default", engine_default("friction.default"))), "pairs": pairs}
        elif friction is not None:
            config["friction"] = {"default": float(friction), "pairs": []}
        p = self.platens
        self._engine = _core.Engine(
            _config_json(config),
            sample.ids,
            sample.positions,
            sample.radii,
            sample.materials,
            sample.velocities,
            sample.angular_velocities,
            sample.fixed_translation,
            sample.fixed_rotation,
            sample.bonds,
            np.array([x.point for x in p], dtype=np.float64).reshape(-1, 2),
            np.array([x.normal for x in p], dtype=np.float64).reshape(-1, 2),
            np.array([x.velocity for x in p], dtype=np.float64).reshape(-1, 2),
            np.array([x.material for x in p], dtype=np.int64).reshape(-1),
            threads,
            json.dumps([x.control for x in p]) if any(x.control != {"type": "velocity"} for x in p) else "[]",
        )
        order = np.argsort(sample.bonds[:, 0], kind="stable")  # the engine takes factors in bond id order
        if sample.strength_factors is not None:
            self._engine.set_bond_strength_factors(np.ascontiguousarray(sample.strength_factors[order]))
        if sample.stiffness_factors is not None:  # sets the time step again, from the stiffer bonds
            self._engine.set_bond_stiffness_factors(np.ascontiguousarray(sample.stiffness_factors[order]))
        self._check_prescribed_motion(sample)

    def _check_prescribed_motion(self, s: Sample) -> None:
        """Refuses a prescribed motion that moves a platen more than the
        smallest radius, or a driven grain more than its own radius (its
        surface, for a rotation), in one step: the same bound as the
        divergence check of a free grain (docs/guide.md), known before the
        run from the input alone."""
        dt = self.dt
        radii = s.radii
        r_min = float(np.min(radii))
        for k, p in enumerate(self.platens):
            speed = float(np.hypot(*p.velocity))
            name, what = f"platens.{k}.velocity", f"{tuple(p.velocity)} m/s"
            if p.control.get("type") in ("force", "contact_servo"):
                speed, name, what = float(p.control.get("max_speed", 0.0)), f"platens.{k}.max_speed", f"{p.control.get('max_speed')} m/s"
            if speed * dt > r_min:
                raise InputError(f"invalid {name}: got {what}, which moves the platen {speed * dt:.3e} m in one step "
                                 f"(dt = {dt:.3e} s), more than the smallest radius {r_min:.3e} m; expected a speed ≤ {r_min / dt:.3e} m/s")
        moving = np.flatnonzero(s.fixed_translation | s.fixed_rotation)
        for r in moving:
            v = float(np.hypot(*s.velocities[r])) if s.fixed_translation[r] else 0.0
            w = abs(float(s.angular_velocities[r])) if s.fixed_rotation[r] else 0.0
            if v * dt > radii[r]:
                raise InputError(f"invalid velocity of driven grain id {s.ids[r]}: got {tuple(s.velocities[r])} m/s, which moves it "
                                 f"{v * dt:.3e} m in one step (dt = {dt:.3e} s), more than its radius {radii[r]:.3e} m; "
                                 f"expected a speed ≤ {radii[r] / dt:.3e} m/s")
            if w * dt > 1.0:
                raise InputError(f"invalid angular velocity of driven grain id {s.ids[r]}: got {s.angular_velocities[r]} rad/s, which "
                                 f"turns it {w * dt:.3e} rad in one step (dt = {dt:.3e} s), its surface more than its radius; "
                                 f"expected at most {1.0 / dt:.3e} rad/s")

    @classmethod
    def from_state(cls, state_json: str, threads: int = 1, sample: Sample | None = None) -> "Simulation":
        """A simulation restored from :meth:`save_state`: it goes on bitwise as
        the saved one would have."""
        return cls(sample, _engine=_core.Engine.from_state(state_json, threads))

    def save_state(self) -> str:
        """The whole engine state as JSON (for restarts)."""
        return self._engine.save_state()

    # -- time ---------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self._engine.time

    @property
    def step(self) -> int:
        return self._engine.step

    @property
    def dt(self) -> float:
        """Time step (s)."""
        return self._engine.dt

    @property
    def critical_dt(self) -> float:
        """Stable time step 2/sqrt(λ_bound) (s): λ_bound the Gershgorin bound on
        the fastest vibration of the bonds and contacts (docs/theory.md, time step),
        at the start (bonds and touching contacts; checked each step after)."""
        return self._engine.critical_dt

    @property
    def config(self) -> dict[str, Any]:
        """The resolved engine config, every default filled in."""
        config: dict[str, Any] = json.loads(self._engine.config_json)
        return config

    def run(self, steps: int) -> None:
        """Advances ``steps`` steps."""
        if steps < 0:
            raise InputError(f"invalid steps: got {steps}, expected a count ≥ 0")
        self._engine.run(int(steps))

    def run_until(self, condition: Callable[["Simulation"], bool], max_steps: int, check_every: int = 100) -> bool:
        """Runs until ``condition(sim)`` is true (checked every ``check_every``
        steps from now) or ``max_steps`` have run: the run loop of every
        command (:func:`grainlink.loop.run_loop`). Returns whether the condition was met."""
        from grainlink.loop import StopConditions, run_loop

        if isinstance(check_every, bool) or not isinstance(check_every, int) or check_every < 1:
            raise InputError(f"invalid check_every: got {check_every!r}, expected a step count ≥ 1")
        if max_steps <= 0:
            return False
        stops = StopConditions(until=condition, max_steps=self.step + max_steps, every=check_every, origin=self.step)
        return run_loop(self, stops) == "until"

    # -- grains ---------------------------------------------------------------
    @property
    def ids(self) -> np.ndarray:
        return self._engine.ids()

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) centres (m)."""
        return self._engine.positions()

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) velocities (m/s)."""
        return self._engine.velocities()

    @property
    def angles(self) -> np.ndarray:
        """(N,) rotations since the reference state (rad)."""
        return self._engine.angles()

    @property
    def angular_velocities(self) -> np.ndarray:
        """(N,) angular velocities (rad/s)."""
        return self._engine.angular_velocities()

    @property
    def forces(self) -> np.ndarray:
        """(N, 2) forces of the last step (N)."""
        return self._engine.forces()

    @property
    def torques(self) -> np.ndarray:
        """(N,) torques of the last step (N·m)."""
        return self._engine.torques()

    @property
    def radii(self) -> np.ndarray:
        return self._engine.radii()

    @property
    def masses(self) -> np.ndarray:
        """(N,) masses ρ π R² L (kg)."""
        return self._engine.masses()

    def set_grain_velocity(self, grain_id: int, velocity: tuple[float, float], angular_velocity: float = 0.0) -> None:
        """Sets a grain's velocity (m/s) and angular velocity (rad/s): the
        prescribed motion of a driven grain, or a kick to a free one."""
        self._engine.set_grain_velocity(int(grain_id), float(velocity[0]), float(velocity[1]), float(angular_velocity))

    # -- bonds ---------------------------------------------------------------
    # Every per-bond array is in increasing bond id (the engine may store
    # bonds in another order, for locality); per-grain arrays are in the
    # sample's order.
    @property
    def bond_ids(self) -> np.ndarray:
        """(M,) bond ids, increasing: the order of every per-bond array."""
        return self._engine.bond_ids()

    @property
    def bond_grains(self) -> np.ndarray:
        """(M, 2) grain ids of each bond."""
        return self._engine.bond_grains()

    @property
    def bond_intact(self) -> np.ndarray:
        return self._engine.bond_intact()

    @property
    def bond_loads(self) -> np.ndarray:
        """(M, 3) f_n (N, > 0 traction), f_t (N), M_γ (N·m) now (computed from the state); 0 once broken."""
        return self._engine.bond_loads()

    @property
    def bond_kinematics(self) -> np.ndarray:
        """(M, 3) d_n (m), d_t (m), γ (rad) of Eq. (1), now."""
        return self._engine.bond_kinematics()

    @property
    def bond_zeta(self) -> np.ndarray:
        """(M,) ζ of each bond's last loads under its own strengths (the
        criterion's × its strength factor; NaN once broken)."""
        return self._engine.bond_zeta()

    @property
    def bond_strength_factors(self) -> np.ndarray:
        """(M,) each bond's strength factor k (dimensionless; 1 for uniform
        bonds): its criterion's strengths × k (docs/material-tests.md, Bond dispersion)."""
        return self._engine.bond_strength_factors()

    @property
    def bond_stiffness_factors(self) -> np.ndarray:
        """(M,) each bond's stiffness factor c (dimensionless; 1 for uniform
        bonds): its law's loads × c at the same displacements."""
        return self._engine.bond_stiffness_factors()

    @property
    def bond_damage(self) -> np.ndarray:
        """(M,) damage D in [0, 1] (softening law; 0 for the brittle one)."""
        return self._engine.bond_damage()

    @property
    def broken_bonds(self) -> int:
        return self._engine.broken_count()

    @property
    def events(self) -> list[BondBroken]:
        """Every rupture so far, in order."""
        n = self._engine.event_count()
        if n > len(self._events):
            new = json.loads(self._engine.events_json(len(self._events)))
            self._events.extend(BondBroken.from_json(e) for e in new)
        return list(self._events)

    # -- contacts and platens --------------------------------------------------
    @property
    def contact_grains(self) -> np.ndarray:
        """(C, 2) grain ids of the grain–grain contacts now."""
        return self._engine.contact_grains()

    @property
    def contact_loads(self) -> np.ndarray:
        """(C, 2) repulsion f_n ≥ 0 (N) and friction f_t (N) of each contact."""
        return self._engine.contact_loads()

    @property
    def platen_forces(self) -> np.ndarray:
        """(P, 2) force the grains exert on each platen (N)."""
        return self._engine.platen_forces()

    @property
    def platen_normal_forces(self) -> np.ndarray:
        """(P,) compressive force on each platen (N), > 0 when squeezed."""
        return self._engine.platen_normal_forces()

    @property
    def platen_displacements(self) -> np.ndarray:
        """(P, 2) travel of each platen since the start (m)."""
        return self._engine.platen_displacements()

    @property
    def platen_velocities(self) -> np.ndarray:
        """(P, 2) velocity of each platen (m/s)."""
        return self._engine.platen_velocities()

    @property
    def platen_points(self) -> np.ndarray:
        return self._engine.platen_points()

    def set_platen_velocity(self, platen: int, velocity: tuple[float, float]) -> None:
        """Changes a platen's prescribed velocity (m/s)."""
        self._engine.set_platen_velocity(int(platen), float(velocity[0]), float(velocity[1]))

    def set_platen_target(self, platen: int, force: float) -> None:
        """Changes the target compressive force (N) of a force-controlled
        platen's servo (an error for a velocity-controlled one)."""
        self._engine.set_platen_target(int(platen), float(force))

    # -- energy -----------------------------------------------------------------
    def energy(self) -> Energy:
        """Every energy (J) now and the balance error."""
        d = json.loads(self._engine.energy_json())
        # The engine writes a non-finite energy as null; it is NaN here.
        return Energy.from_json(d)

    def kinetic_to_elastic(self) -> float:
        """Kinetic over elastic energy: small when loading is quasi-static."""
        return self._engine.kinetic_to_elastic()
