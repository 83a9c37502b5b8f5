"""Types of the compiled engine ``grainlink._core`` (the PyO3 binding, python/src/lib.rs).

Written from the binding's sources; ``python/tests/test_stub.py`` checks that it names
exactly what the extension exports, with the same parameters and defaults. Arrays are
per grain (N, in the order the grains were given), per bond (M, in bond id order), per
contact (C) or per platen (P). SI units: m, s, kg, N, N·m, rad, Pa, J.
"""

from typing import final

import numpy as np
import numpy.typing as npt

__version__: str
#: The most grains an engine, a deposit or a compaction accepts (the engine's bound).
MAX_GRAINS: int

_F64 = npt.NDArray[np.float64]
_U64 = npt.NDArray[np.uint64]
_I64 = npt.NDArray[np.int64]
_U32 = npt.NDArray[np.uint32]
_Bool = npt.NDArray[np.bool_]

class InputError(ValueError):
    """Bad input: the message names the field or grain, the value and what was expected."""

class SimulationError(RuntimeError):
    """The run became unphysical (non-finite state, a grain or platen moving a radius in one
    step, an energy balance error beyond max_energy_error), or an internal error."""

@final
class Engine:
    """The engine: grains, bonds, platens and the laws, advanced in steps."""

    def __init__(
        self,
        config_json: str,
        ids: _U64,
        positions: _F64,
        radii: _F64,
        materials: _I64,
        velocities: _F64,
        angular_velocities: _F64,
        fixed_translation: _Bool,
        fixed_rotation: _Bool,
        bonds: _U64,
        platen_points: _F64,
        platen_normals: _F64,
        platen_velocities: _F64,
        platen_materials: _I64,
        threads: int = 1,
        platen_controls_json: str = "[]",
    ) -> None:
        """Per grain (N,) ids, (N, 2) positions (m), (N,) radii (m), material indices,
        (N, 2) velocities (m/s), (N,) angular velocities (rad/s), fixities; bonds (M, 3):
        bond id, grain id i, grain id j; per platen (P, 2) points (m), normals, velocities
        (m/s), (P,) material indices; ``threads`` 0 = one per core; the platens' controls
        as a JSON list (empty: every platen velocity-driven)."""

    @staticmethod
    def from_state(state_json: str, threads: int = 1) -> Engine:
        """Restores an engine from a state written by ``save_state``."""

    def save_state(self) -> str:
        """The whole state as JSON, for restarts (bitwise)."""

    def run(self, steps: int) -> None:
        """Advances ``steps`` steps, without holding the interpreter."""

    @property
    def time(self) -> float:
        """Simulated time (s)."""

    @property
    def step(self) -> int:
        """Steps done."""

    @property
    def dt(self) -> float:
        """Time step (s)."""

    @property
    def critical_dt(self) -> float:
        """Critical time step of the stiffest spring (s)."""

    @property
    def config_json(self) -> str:
        """The resolved config, as JSON."""

    def ids(self) -> _U64:
        """(N,) grain ids."""

    def positions(self) -> _F64:
        """(N, 2) centres (m)."""

    def velocities(self) -> _F64:
        """(N, 2) velocities (m/s)."""

    def forces(self) -> _F64:
        """(N, 2) resultant force on each grain (N)."""

    def angles(self) -> _F64:
        """(N,) rotation of each grain since the reference state (rad)."""

    def angular_velocities(self) -> _F64:
        """(N,) angular velocities (rad/s)."""

    def torques(self) -> _F64:
        """(N,) resultant moment on each grain (N·m)."""

    def radii(self) -> _F64:
        """(N,) radii (m)."""

    def masses(self) -> _F64:
        """(N,) masses (kg)."""

    def bond_ids(self) -> _U64:
        """(M,) bond ids, ascending."""

    def bond_grains(self) -> _U64:
        """(M, 2) grain ids of each bond."""

    def bond_intact(self) -> _Bool:
        """(M,) whether each bond is intact."""

    def bond_loads(self) -> _F64:
        """(M, 3): f_n (N), f_t (N), M_γ (N·m) at the last step."""

    def bond_kinematics(self) -> _F64:
        """(M, 3): d_n (m), d_t (m), γ (rad) now."""

    def contact_grains(self) -> _U64:
        """(C, 2) grain ids of the grain–grain contacts now."""

    def contact_loads(self) -> _F64:
        """(C, 2): repulsion f_n ≥ 0 (N) and friction f_t (N) of each contact."""

    def platen_forces(self) -> _F64:
        """(P, 2) force the grains exert on each platen (N)."""

    def platen_displacements(self) -> _F64:
        """(P, 2) travel of each platen since the start (m)."""

    def platen_points(self) -> _F64:
        """(P, 2) current point of each platen (m)."""

    def platen_normal_forces(self) -> _F64:
        """(P,) compressive force on each platen (N), > 0 when the sample is squeezed."""

    def platen_velocities(self) -> _F64:
        """(P, 2) velocity of each platen (m/s)."""

    def set_platen_velocity(self, platen: int, vx: float, vy: float) -> None:
        """Sets the velocity (m/s) of platen ``platen`` (its index)."""

    def set_platen_target(self, platen: int, force: float) -> None:
        """Changes the target compressive force (N) of a force-controlled platen."""

    def set_grain_velocity(self, id: int, vx: float, vy: float, angular: float) -> None:
        """Sets a grain's velocity (m/s) and angular velocity (rad/s); for a driven grain
        this is its prescribed motion."""

    def bond_zeta(self) -> _F64:
        """(M,) ζ of each bond's last loads under the config's criterion, its strengths ×
        the bond's strength factor (NaN once broken; dimensionless)."""

    def bond_strength_factors(self) -> _F64:
        """(M,) strength factor of each bond (dimensionless; 1 for uniform bonds)."""

    def set_bond_strength_factors(self, factors: _F64) -> None:
        """Sets each bond's strength factor (M values in bond id order, finite, > 0; an
        empty array makes the bonds uniform)."""

    def bond_stiffness_factors(self) -> _F64:
        """(M,) stiffness factor of each bond (dimensionless; 1 for uniform bonds)."""

    def set_bond_stiffness_factors(self, factors: _F64) -> None:
        """Sets each bond's stiffness factor (M values in bond id order, finite, > 0;
        empty: uniform), before the first step (linear_elastic_brittle only)."""

    def bond_damage(self) -> _F64:
        """(M,) damage D of each bond (dimensionless; 0 for the brittle law)."""

    def events_json(self, start: int = 0) -> str:
        """Rupture events from index ``start`` on, as JSON (a list of objects)."""

    def event_count(self) -> int:
        """Rupture events so far."""

    def broken_count(self) -> int:
        """Bonds broken so far."""

    def energy_json(self) -> str:
        """Every energy (J) and the balance error, as JSON."""

    def kinetic_to_elastic(self) -> float:
        """Kinetic over elastic energy (bonds and contacts; dimensionless): small when loading
        is quasi-static (0 with neither, infinite with kinetic energy and no elastic)."""

def find_pairs(positions: _F64, radii: _F64, margin: float) -> _U32:
    """(K, 2) every pair (i, j), i < j (row indices), of discs closer than ``margin`` (m):
    |C_iC_j| < R_i + R_j + margin."""

def evaluate_criterion(criterion_json: str, loads: _F64) -> _F64:
    """The rupture criterion ``criterion_json`` (a tagged dict) on (K, 3) loads (f_n N,
    f_t N, M N·m): (K, 5) columns term 1, term 2, term 3, ζ, load factor s."""

def bench_lattice(
    discs: int,
    steps: int,
    threads: int,
    instruction_set: str = "auto",
    bond_law: str = "linear_elastic_brittle",
) -> str:
    """The lattice throughput benchmark's report, as JSON."""

def deposit(n: int, r_min: float, r_max: float, width: float, seed: int) -> tuple[_F64, _F64]:
    """A random polydisperse packing by sequential deposition: ((N, 2) centres m, (N,)
    radii m)."""

def compact(
    radii: _F64,
    vertices: _F64,
    disc: tuple[float, float, float],
    confining_stress: float,
    seed: int,
    tolerance: float = 0.02,
    overlap_ratio: float = 1e-4,
    kinetic_ratio: float = 1e-2,
    max_steps: int = 1_000_000,
) -> tuple[_F64, _F64, _U32, str]:
    """Compacts discs of radii ``radii`` (m) in the polygon ``vertices`` ((K, 2), m) or,
    with no vertices, the disc (x, y, radius) (m) to the isotropic stress
    ``confining_stress`` (Pa): ((N, 2) centres m, (N,) radii m, (N,) index of each grain
    in ``radii``, a JSON report)."""

def config_schema() -> str:
    """The JSON schema of the engine config (every parameter, its doc and default)."""

def output_schema() -> str:
    """The JSON schemas of the engine's reports (``BondBroken``, ``EnergyReport``), by name."""

def bond_law_stiffness(law_json: str) -> str:
    """A bond law's stiffness along each pure path, as JSON ``{tensile, compressive, shear,
    rotational}`` (N/m, N·m/rad)."""

def default_config() -> str:
    """The default config, as JSON."""

def resolve_config(config_json: str) -> str:
    """Validates a config given as JSON and returns it resolved with defaults."""
