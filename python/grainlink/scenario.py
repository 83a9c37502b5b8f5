"""Scenario files: one TOML file describes a whole run (sample, materials and
laws, loading, time and stop conditions, damping, outputs). Every key is
documented in docs/scenario.md; the paper's cases are in examples/.

``Scenario.load(path)`` validates the file and the geometry before anything
runs: errors name the key path (or the grain id), the value and what was
expected. ``scenario.run(out)`` runs it and writes the outputs."""

from __future__ import annotations

import csv
import difflib
import json
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from grainlink import laws
from grainlink._core import InputError
from grainlink.sample import Material, Platen, Sample

Vec = tuple[float, float]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)


class ScenarioInfo(Strict):
    name: str = Field("", description="A name for the outputs.")
    seed: int = Field(0, ge=0, description="Seed of the random generators (sample.generator = 'random_packing').")


class SampleSection(Strict):
    generator: Literal["delenne2002", "triangular_rows", "random_packing", "file"] = Field(
        "delenne2002", description="How the grains are made: the paper's sample, rows of tangent discs, a random "
                                   "polydisperse packing by sequential deposition, or a file.")
    count: int = Field(1000, ge=1, description="random_packing: number of discs.")
    radius_min: float = Field(0.002, gt=0, description="random_packing: smallest radius (m); radii uniform up to radius.")
    width: Optional[float] = Field(None, gt=0, description="random_packing: width of the deposition box (m); default about square.")
    defect: Optional[Union[int, list[int]]] = Field(None, description="delenne2002: disc number(s) removed (1-33).")
    rows: Optional[list[Annotated[int, Field(ge=1)]]] = Field(
        None, description="delenne2002, triangular_rows: discs per row, bottom to top (default 6, 5, 6, 5, 6, 5).")
    radius: float = Field(0.004, gt=0, description="delenne2002, triangular_rows: disc radius; random_packing: largest radius (m).")
    grains: Optional[str] = Field(None, description="file: CSV of grains, columns id,x_m,y_m,radius_m[,material] "
                                                    "(path relative to the scenario file).")
    bonds: str = Field("contacts", description="'contacts' (bond every pair within gap_tolerance), 'none', or a CSV "
                                               "of bonds with columns id,grain_i,grain_j.")
    gap_tolerance: float = Field(1e-9, ge=0, description="Gap within which tangent discs are bonded (m).")
    overlap_tolerance: float = Field(1e-6, ge=0, description="Largest initial overlap of two grains (m).")
    length: float = Field(0.06, gt=0, description="Out-of-plane length L of the cylinders (m).")
    material: int = Field(0, ge=0, description="Material index of the grains (a file's column overrides it).")

    @model_validator(mode="after")
    def _needs_file(self):
        if self.generator == "file" and not self.grains:
            raise ValueError("generator 'file' needs sample.grains, the path of a grains CSV")
        return self


class MaterialEntry(Strict):
    name: str = Field("aluminium", description="A name for outputs.")
    density: float = Field(2700.0, gt=0, description="Density ρ (kg/m³).")


class FrictionPair(Strict):
    materials: tuple[Annotated[int, Field(ge=0)], Annotated[int, Field(ge=0)]] = Field(..., description="Two material indices.")
    coefficient: float = Field(..., ge=0, description="μ for that pair.")


class FrictionSection(Strict):
    default: float = Field(0.3, ge=0, description="μ for every pair of materials not listed.")
    pairs: list[FrictionPair] = Field(default_factory=list, description="μ for given pairs of materials.")


class PlatenEntry(Strict):
    side: Optional[Literal["bottom", "top", "left", "right"]] = Field(
        None, description="Place the platen touching the sample on this side (or give point and normal).")
    point: Optional[Vec] = Field(None, description="A point of the platen's surface (m).")
    normal: Optional[Vec] = Field(None, description="Normal pointing into the sample.")
    velocity: Vec = Field((0.0, 0.0), description="Prescribed velocity (m/s), with control 'velocity'.")
    material: int = Field(0, ge=0, description="Material index.")
    control: Literal["velocity", "force"] = Field("velocity", description="Velocity control, or a force servo.")
    force: Optional[float] = Field(None, description="control 'force': target compressive force (N).")
    gain: float = Field(1e-6, gt=0, description="control 'force': servo gain (m/s per N).")
    max_speed: float = Field(0.05, gt=0, description="control 'force': largest platen speed (m/s).")

    @model_validator(mode="after")
    def _placed(self):
        if self.side is None and (self.point is None or self.normal is None):
            raise ValueError("a platen needs a side, or a point and a normal")
        if self.control == "force" and self.force is None:
            raise ValueError("control 'force' needs force, the target compressive force (N)")
        return self


class DrivenEntry(Strict):
    ids: list[int] = Field(..., description="Grain ids driven.")
    velocity: Vec = Field((0.0, 0.0), description="Prescribed velocity (m/s).")
    angular_velocity: float = Field(0.0, description="Prescribed angular velocity (rad/s).")
    translation: bool = Field(True, description="Drive the translation.")
    rotation: bool = Field(True, description="Drive the rotation.")


class LoadingSection(Strict):
    gravity: Vec = Field((0.0, 0.0), description="Gravity (m/s²).")


class TimeSection(Strict):
    dt: Union[float, Literal["auto"]] = Field("auto", description="Time step (s), or 'auto' (dt_fraction × the stable step).")
    dt_fraction: float = Field(0.35, gt=0, le=0.4, description="Fraction of the stable step 2/sqrt(λ_bound) when dt is 'auto' (docs/theory.md, time step).")
    threads: int = Field(1, ge=1, description="Threads (results are bitwise the same for any number).")


class DampingSection(Strict):
    local: float = Field(0.0, ge=0, lt=1, description="Local damping coefficient α of grain motion; 0 is off.")


class StopSection(Strict):
    duration: Optional[float] = Field(None, gt=0, description="Stop at this simulated time (s).")
    max_steps: int = Field(10_000_000, ge=1, description="Stop after this many steps.")
    platen: Optional[int] = Field(None, ge=0, description="The platen watched by platen_travel and force_drop "
                                                          "(default: the last platen).")
    platen_travel: Optional[float] = Field(None, gt=0, description="Stop when the watched platen has travelled this far (m).")
    force_drop: Optional[float] = Field(None, gt=0, lt=1, description="Stop when, after a rupture, the watched platen's "
                                                                      "force falls below this fraction of its peak.")
    broken_bonds: Optional[int] = Field(None, ge=1, description="Stop once this many bonds have broken.")


class OutputSection(Strict):
    every: int = Field(1000, ge=1, description="Steps between two rows of series.csv (and checks of the stop conditions).")
    snapshots: int = Field(0, ge=0, description="Steps between two VTK snapshots; 0 writes only the last one.")
    vtk: bool = Field(True, description="Write VTK snapshots (grains and bonds) for ParaView.")
    events: bool = Field(True, description="Write events.csv.")
    state: bool = Field(True, description="Write the restart file state.json at the end.")
    flush_seconds: float = Field(2.0, gt=0, description="Wall time between two rewrites of series.csv and events.csv (s).")


class ScenarioModel(Strict):
    scenario: ScenarioInfo = Field(default_factory=ScenarioInfo)
    sample: SampleSection = Field(default_factory=SampleSection)
    materials: list[MaterialEntry] = Field(default_factory=lambda: [MaterialEntry()])
    friction: FrictionSection = Field(default_factory=FrictionSection)
    bond_law: dict[str, Any] = Field(default_factory=lambda: {"type": "linear_elastic_brittle"})
    criterion: dict[str, Any] = Field(default_factory=lambda: {"type": "paraboloid"})
    contact_law: dict[str, Any] = Field(default_factory=lambda: {"type": "viscous_coulomb"})
    platens: list[PlatenEntry] = Field(default_factory=list)
    driven: list[DrivenEntry] = Field(default_factory=list)
    loading: LoadingSection = Field(default_factory=LoadingSection)
    time: TimeSection = Field(default_factory=TimeSection)
    damping: DampingSection = Field(default_factory=DampingSection)
    stop: StopSection = Field(default_factory=StopSection)
    output: OutputSection = Field(default_factory=OutputSection)


def _model_at(loc: tuple) -> type[BaseModel] | None:
    """The pydantic model that holds the key at ``loc`` (for suggestions)."""
    model: Any = ScenarioModel
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part) if isinstance(model, type) and issubclass(model, BaseModel) else None
        if field is None:
            return None
        ann = field.annotation
        args = getattr(ann, "__args__", ())
        inner = next((a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)), None)
        if inner is None:
            return None
        model = inner
    return model


def _explain(e: ValidationError, data: dict) -> str:
    err = e.errors()[0]
    loc = tuple(err["loc"])
    path = ".".join(str(p) if not isinstance(p, int) else f"[{p}]" for p in loc).replace(".[", "[")
    if err["type"] == "extra_forbidden":
        model = _model_at(loc)
        names = list(model.model_fields) if model is not None else []
        near = difflib.get_close_matches(str(loc[-1]), names, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        return f"invalid scenario key {path}: unknown key{hint} (expected one of {', '.join(names)})"
    value = err.get("input")
    return f"invalid scenario key {path}: got {value!r}, expected {err['msg'].lower()}"


def _read_csv(path: Path, key: str, columns: list[str]) -> list[dict]:
    if not path.is_file():
        raise InputError(f"invalid scenario key {key}: file {path} does not exist")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise InputError(f"invalid scenario key {key}: {path} has no data rows")
    missing = [c for c in columns if c not in rows[0]]
    if missing:
        raise InputError(f"invalid scenario key {key}: {path} lacks the columns {missing} (has {list(rows[0])})")
    return rows


class Scenario:
    """A validated scenario: ``Scenario.load(path)``, then ``run(out)``."""

    def __init__(self, model: ScenarioModel, base: Path, source: str = "") -> None:
        self.model = model
        self.base = base
        self.source = source
        self.bond_law = laws.from_dict("bond_law", model.bond_law)
        self.criterion = laws.from_dict("criterion", model.criterion)
        self.contact_law = laws.from_dict("contact_law", model.contact_law)
        n_mat = len(model.materials)
        for k, p in enumerate(model.platens):
            if p.material >= n_mat:
                raise InputError(f"invalid scenario key platens[{k}].material: got {p.material}, expected an index below {n_mat}")
        for k, p in enumerate(model.friction.pairs):
            for m in p.materials:
                if m >= n_mat:
                    raise InputError(f"invalid scenario key friction.pairs[{k}].materials: got {m}, expected an index below {n_mat}")
        self.sample = self._build_sample()
        self.platen_list = self._build_platens()
        # Building the engine checks every grain (radius, coordinates), the laws and dt.
        self._prepared = self.simulation()
        self._check_geometry()

    @classmethod
    def load(cls, path: str | Path) -> "Scenario":
        path = Path(path)
        if not path.is_file():
            raise InputError(f"invalid scenario: file {path} does not exist")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise InputError(f"invalid scenario {path}: {e}") from None
        return cls.from_dict(data, path.parent, str(path))

    @classmethod
    def from_dict(cls, data: dict, base: str | Path = ".", source: str = "") -> "Scenario":
        try:
            model = ScenarioModel.model_validate(data)
        except ValidationError as e:
            raise InputError(_explain(e, data)) from None
        return cls(model, Path(base), source)

    def resolved(self) -> dict:
        """The scenario with every default filled in (laws included)."""
        d = self.model.model_dump(mode="json")
        d["bond_law"] = self.bond_law.to_dict()
        d["criterion"] = self.criterion.to_dict()
        d["contact_law"] = self.contact_law.to_dict()
        return d

    # -- building ---------------------------------------------------------------
    def _build_sample(self) -> Sample:
        from grainlink import samples

        s = self.model.sample
        if s.generator == "delenne2002":
            kw = {"rows": s.rows} if s.rows else {}
            sample = samples.delenne2002(s.defect, radius=s.radius, gap_tolerance=s.gap_tolerance, **kw)
        elif s.generator == "random_packing":
            if s.radius_min > s.radius:
                raise InputError(f"invalid scenario key sample.radius_min: got {s.radius_min}, expected at most sample.radius = {s.radius}")
            sample = samples.random_packing(s.count, s.radius_min, s.radius, s.width, self.model.scenario.seed,
                                            bonded=s.bonds != "none", gap_tolerance=s.gap_tolerance)
        elif s.generator == "triangular_rows":
            centres, ids = samples.triangular_rows(s.rows or samples.DELENNE2002_ROWS, s.radius)
            sample = Sample.from_arrays(centres, np.full(len(ids), s.radius), ids=ids, bonds="contacts", gap_tolerance=s.gap_tolerance)
        else:
            rows = _read_csv(self.base / s.grains, "sample.grains", ["id", "x_m", "y_m", "radius_m"])
            try:
                ids = np.array([int(r["id"]) for r in rows], dtype=np.uint64)
                pos = np.array([(float(r["x_m"]), float(r["y_m"])) for r in rows])
                rad = np.array([float(r["radius_m"]) for r in rows])
                mat = np.array([int(r.get("material") or s.material) for r in rows])
            except ValueError as e:
                raise InputError(f"invalid scenario key sample.grains: {e}") from None
            if s.bonds == "contacts":
                bonds = "contacts"
            elif s.bonds == "none":
                bonds = None
            else:
                brows = _read_csv(self.base / s.bonds, "sample.bonds", ["id", "grain_i", "grain_j"])
                bonds = np.array([(int(r["id"]), int(r["grain_i"]), int(r["grain_j"])) for r in brows], dtype=np.uint64)
            sample = Sample.from_arrays(pos, rad, ids=ids, bonds=bonds, gap_tolerance=s.gap_tolerance, materials=mat)
        if s.generator != "file":
            sample.materials[:] = s.material
            if s.bonds == "none":
                sample.bonds = np.zeros((0, 3), dtype=np.uint64)
        n_mat = len(self.model.materials)
        bad = np.flatnonzero(sample.materials >= n_mat)
        if len(bad):
            raise InputError(f"invalid material of grain id {sample.ids[bad[0]]}: got {sample.materials[bad[0]]}, "
                             f"expected an index below {n_mat}")
        for k, d in enumerate(self.model.driven):
            for gid in d.ids:
                rows = np.flatnonzero(sample.ids == gid)
                if len(rows) != 1:
                    raise InputError(f"invalid scenario key driven[{k}].ids: grain id {gid} is not in the sample")
                r = rows[0]
                sample.fixed_translation[r] |= d.translation
                sample.fixed_rotation[r] |= d.rotation
                if d.translation:
                    sample.velocities[r] = d.velocity
                if d.rotation:
                    sample.angular_velocities[r] = d.angular_velocity
        return sample

    def _build_platens(self) -> list[Platen]:
        pos, rad = self.sample.positions, self.sample.radii
        box = {"bottom": ((0.0, float(np.min(pos[:, 1] - rad))), (0.0, 1.0)),
               "top": ((0.0, float(np.max(pos[:, 1] + rad))), (0.0, -1.0)),
               "left": ((float(np.min(pos[:, 0] - rad)), 0.0), (1.0, 0.0)),
               "right": ((float(np.max(pos[:, 0] + rad)), 0.0), (-1.0, 0.0))}
        out = []
        for p in self.model.platens:
            point, normal = box[p.side] if p.side else (p.point, p.normal)
            control = {"type": "velocity"} if p.control == "velocity" else {
                "type": "force", "target": p.force, "gain": p.gain, "max_speed": p.max_speed}
            out.append(Platen(point=tuple(point), normal=tuple(normal), velocity=tuple(p.velocity), material=p.material, control=control))
        return out

    def _check_geometry(self) -> None:
        """Overlaps beyond the tolerance and grains beyond a platen, before anything runs."""
        from grainlink import _core

        s = self.sample
        tol = self.model.sample.overlap_tolerance
        pairs = _core.find_pairs(s.positions, s.radii, 0.0).astype(np.int64)
        if len(pairs):
            d = np.linalg.norm(s.positions[pairs[:, 1]] - s.positions[pairs[:, 0]], axis=1)
            overlap = s.radii[pairs[:, 0]] + s.radii[pairs[:, 1]] - d
            worst = int(np.argmax(overlap))
            if overlap[worst] > tol:
                i, j = pairs[worst]
                raise InputError(f"invalid sample: grains {s.ids[i]} and {s.ids[j]} overlap by {overlap[worst]:.3e} m, "
                                 f"expected at most sample.overlap_tolerance = {tol:g} m")
        for k, p in enumerate(self.platen_list):
            n = np.asarray(p.normal, dtype=float)
            n = n / np.linalg.norm(n)
            gap = (s.positions - np.asarray(p.point)) @ n - s.radii
            worst = int(np.argmin(gap))
            if gap[worst] < -tol:
                raise InputError(f"invalid sample: grain {s.ids[worst]} is {-gap[worst]:.3e} m beyond platen {k} "
                                 f"(point {p.point}, normal {p.normal}), expected every grain on the sample's side")

    def simulation(self, threads: int | None = None):
        """A new engine for this scenario (the one built by the checks, the first time)."""
        from grainlink.simulation import Simulation

        prepared = self.__dict__.pop("_prepared", None)
        if prepared is not None and (threads or self.model.time.threads) == self.model.time.threads:
            return prepared
        m = self.model
        pairs = {(p.materials[0], p.materials[1]): p.coefficient for p in m.friction.pairs}
        pairs["default"] = m.friction.default
        return Simulation(
            self.sample,
            bond_law=self.bond_law,
            criterion=self.criterion,
            contact_law=self.contact_law,
            materials=[Material(x.name, x.density) for x in m.materials],
            friction=pairs,
            platens=self.platen_list,
            length=m.sample.length,
            dt=None if m.time.dt == "auto" else m.time.dt,
            dt_fraction=m.time.dt_fraction,
            local_damping=m.damping.local,
            gravity=m.loading.gravity,
            threads=threads or m.time.threads,
        )

    def run(self, out: str | Path, restart: str | Path | None = None, progress: bool = False, threads: int | None = None):
        """Runs the scenario into ``out`` (see docs/scenario.md for the files)
        and returns its :class:`grainlink.results.Results`."""
        from grainlink.runner import run_scenario

        return run_scenario(self, Path(out), restart=None if restart is None else Path(restart), progress=progress, threads=threads)
