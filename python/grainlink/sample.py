"""A sample: grains (centres, radii, ids, materials), bonds, and platens."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from grainlink import _core
from grainlink._core import InputError
from grainlink.schema import engine_default


@dataclass
class Material:
    """A grain or platen material: a name and a density ρ (kg/m³); by
    default the engine's (one aluminium)."""

    name: str = engine_default("materials.name")
    density: float = engine_default("materials.density")

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "density": float(self.density)}


@dataclass
class Platen:
    """A rigid straight platen.

    point: a point of its surface (m); normal: unit normal pointing into the
    sample; velocity: prescribed velocity (m/s); material: material index;
    control: ``{"type": "velocity"}``, ``{"type": "force", "target": N,
    "gain": m/s per N, "max_speed": m/s}`` (a servo on the compressive force)
    or ``{"type": "contact_servo", "target": N, "fraction": (0, 1],
    "max_speed": m/s}`` (a servo that moves with the grains it touches and
    closes that fraction of its force's gap a step, its gain set from their
    contact stiffness; max_speed bounds its speed relative to them).
    """

    point: tuple[float, float]
    normal: tuple[float, float]
    velocity: tuple[float, float] = (0.0, 0.0)
    material: int = 0
    control: dict[str, Any] = field(default_factory=lambda: {"type": "velocity"})


@dataclass
class Sample:
    """Grains and their bonds in the reference state.

    positions: (N, 2) centres (m); radii: (N,) radii (m); ids: (N,) stable
    integer ids; materials: (N,) material indices; bonds: (M, 3) rows of
    (bond id, grain id i, grain id j); fixed_translation / fixed_rotation:
    (N,) booleans for driven degrees of freedom; strength_factors: None
    (uniform bonds, the criterion's strengths) or (M,) per-bond factors,
    finite and > 0, in the order of ``bonds``' rows, each × every strength of
    the bond's criterion; stiffness_factors: likewise, × the bond law's loads
    (linear_elastic_brittle only) (docs/material-tests.md, Bond dispersion).
    """

    positions: np.ndarray
    radii: np.ndarray
    ids: np.ndarray
    bonds: np.ndarray
    # None: __post_init__ puts the default array of the right shape (zeros)
    # in its place, so that every instance holds arrays.
    materials: np.ndarray = field(default=None)  # type: ignore[arg-type]
    fixed_translation: np.ndarray = field(default=None)  # type: ignore[arg-type]
    fixed_rotation: np.ndarray = field(default=None)  # type: ignore[arg-type]
    velocities: np.ndarray = field(default=None)  # type: ignore[arg-type]
    angular_velocities: np.ndarray = field(default=None)  # type: ignore[arg-type]
    strength_factors: np.ndarray | None = None
    stiffness_factors: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.positions = np.ascontiguousarray(self.positions, dtype=np.float64).reshape(-1, 2)
        n = len(self.positions)
        self.radii = np.ascontiguousarray(self.radii, dtype=np.float64).reshape(n)
        self.ids = np.ascontiguousarray(self.ids, dtype=np.uint64).reshape(n)
        self.bonds = np.ascontiguousarray(self.bonds, dtype=np.uint64).reshape(-1, 3)
        defaults = {
            "materials": (np.zeros(n, dtype=np.int64), np.int64),
            "fixed_translation": (np.zeros(n, dtype=bool), bool),
            "fixed_rotation": (np.zeros(n, dtype=bool), bool),
            "velocities": (np.zeros((n, 2)), np.float64),
            "angular_velocities": (np.zeros(n), np.float64),
        }
        for name, (default, dtype) in defaults.items():
            value = getattr(self, name)
            arr = default if value is None else np.ascontiguousarray(value, dtype=dtype)
            if arr.shape != default.shape:
                raise InputError(f"invalid {name}: got shape {arr.shape}, expected {default.shape}")
            setattr(self, name, arr)
        for name in ("strength_factors", "stiffness_factors"):
            if getattr(self, name) is None:
                continue
            k = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if k.shape != (len(self.bonds),):
                raise InputError(f"invalid {name}: got shape {k.shape}, expected ({len(self.bonds)},), one per bond")
            bad = np.flatnonzero(~(np.isfinite(k) & (k > 0)))
            if len(bad):
                raise InputError(f"invalid {name}: bond id {self.bonds[bad[0], 0]} has {k[bad[0]]!r}, "
                                 "expected a finite factor > 0")
            setattr(self, name, k)

    @classmethod
    def from_arrays(
        cls,
        positions: ArrayLike,
        radii: ArrayLike,
        ids: ArrayLike | None = None,
        bonds: str | ArrayLike | None = "contacts",
        gap_tolerance: float = 1e-9,
        **kwargs: Any,
    ) -> "Sample":
        """A sample from centres (m) and radii (m).

        bonds: ``"contacts"`` bonds every pair whose gap |C_iC_j| − (R_i + R_j)
        lies within ±gap_tolerance (m); an (M, 2) array of grain id pairs or
        (M, 3) of (bond id, i, j) gives them explicitly; None makes none.
        ids default to 1..N.
        """
        positions = np.ascontiguousarray(positions, dtype=np.float64)
        radii = np.ascontiguousarray(radii, dtype=np.float64)
        if positions.ndim != 2 or positions.shape[1] != 2:
            raise InputError(f"invalid positions: got shape {positions.shape}, expected (N, 2)")
        if radii.shape != (len(positions),):
            raise InputError(f"invalid radii: got shape {radii.shape}, expected ({len(positions)},)")
        ids = np.arange(1, len(positions) + 1, dtype=np.uint64) if ids is None else np.asarray(ids, dtype=np.uint64)
        if isinstance(bonds, str):
            if bonds != "contacts":
                raise InputError(f"invalid bonds: got {bonds!r}, expected 'contacts', an array or None")
            pairs = bonds_at_contacts(positions, radii, gap_tolerance)
            table = np.column_stack([np.arange(1, len(pairs) + 1, dtype=np.uint64), ids[pairs[:, 0]], ids[pairs[:, 1]]])
        elif bonds is None:
            table = np.zeros((0, 3), dtype=np.uint64)
        else:
            b = np.asarray(bonds, dtype=np.uint64)
            if b.ndim == 2 and b.shape[1] == 2:
                table = np.column_stack([np.arange(1, len(b) + 1, dtype=np.uint64), b])
            elif b.ndim == 2 and b.shape[1] == 3:
                table = b
            else:
                raise InputError(f"invalid bonds: got shape {b.shape}, expected (M, 2) grain id pairs or (M, 3) (id, i, j)")
        return cls(positions=positions, radii=radii, ids=ids, bonds=table, **kwargs)

    def __len__(self) -> int:
        return len(self.positions)

    def slot(self, grain_id: int) -> int:
        """Row of the grain with this id."""
        rows = np.flatnonzero(self.ids == grain_id)
        if len(rows) != 1:
            raise InputError(f"invalid grain id: got {grain_id}, expected the id of one grain of the sample")
        return int(rows[0])


def bonds_at_contacts(positions: np.ndarray, radii: np.ndarray, gap_tolerance: float) -> np.ndarray:
    """Row pairs (i, j), i < j, whose gap |C_iC_j| − (R_i + R_j) is within
    ±gap_tolerance (m). O(N) by the engine's cell list."""
    if not gap_tolerance >= 0:
        raise InputError(f"invalid gap_tolerance: got {gap_tolerance}, expected a distance ≥ 0 (m)")
    pairs = _core.find_pairs(positions, radii, float(gap_tolerance)).astype(np.int64)
    if len(pairs) == 0:
        return pairs.reshape(0, 2)
    d = np.linalg.norm(positions[pairs[:, 1]] - positions[pairs[:, 0]], axis=1)
    gap = d - radii[pairs[:, 0]] - radii[pairs[:, 1]]
    near: np.ndarray = pairs[np.abs(gap) <= gap_tolerance]
    return near
