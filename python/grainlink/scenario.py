"""Scenario files: one TOML file describes a whole run (sample, materials and
laws, loading, time and stop conditions, damping, outputs). Every key is
documented in docs/scenario.md; the paper's cases are in examples/.

``Scenario.load(path)`` validates the file and the geometry before anything
runs: errors name the key in the scenario's dotted form (``platens.1.force``,
an element of an array of tables by its index), or the grain id, the value
and what was expected. Types are strict: a string is not a number, nor a
number a boolean; NaN and infinities are refused everywhere.
``scenario.run(out)`` runs it and writes the outputs."""

from __future__ import annotations

import csv
import difflib
import io
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Callable, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model, model_validator

from grainlink import _core, dispersion, laws
from grainlink.dispersion import DispersionSection
from grainlink._core import InputError
from grainlink.genesis import CompactedKeys, CompactedSample
from grainlink.inputs import read_text, read_toml
from grainlink.material_settings import BOUNDS, DEFAULT_CONFINING, TESTS, TestSettings
from grainlink.sample import Material, Platen, Sample
from grainlink.schema import engine_bounds, engine_default, engine_doc, engine_field

if TYPE_CHECKING:
    from pydantic_core import ErrorDetails

    from grainlink.material_settings import TestResult
    from grainlink.results import Results
    from grainlink.simulation import Simulation

#: A 2D vector (two finite numbers).
Vec = Annotated[list[float], Field(min_length=2, max_length=2)]
#: The largest count of grains a generator is asked for: the engine's bound
#: (config.rs, ``bounds::GRAINS``: 1e7 discs take about 3 GB), refused before allocating.
MAX_GRAINS = _core.MAX_GRAINS
#: The largest step count accepted (a run of 1e12 steps would take years).
MAX_STEPS = 10**12
#: The radii, lengths and coordinates accepted (m): the engine's bounds of a
#: length (config.rs, ``bounds::LENGTH``), read from its schema. Below,
#: masses and the time step underflow towards 0; beyond, the cell list of the
#: neighbour search cannot be sized.
MIN_LENGTH, MAX_LENGTH = engine_bounds("length")["ge"], engine_bounds("length")["le"]

#: Where each key of the engine's config sits in a scenario file: (section,
#: key), or (section,) for a section that is the engine's key itself. The
#: key's name, default, doc, unit and bounds are the engine's (schema.py);
#: this is the one mapping between the two, and every engine key is in it.
ENGINE_KEYS: dict[str, tuple[str, ...]] = {
    "length": ("sample", "length"),
    "materials": ("materials",),
    "friction": ("friction",),
    "bond_law": ("bond_law",),
    "criterion": ("criterion",),
    "contact_law": ("contact_law",),
    "dt": ("time", "dt"),
    "dt_fraction": ("time", "dt_fraction"),
    "local_damping": ("damping", "local_damping"),
    "gravity": ("loading", "gravity"),
    "skin_fraction": ("speed", "skin_fraction"),
    "sort_interval": ("speed", "sort_interval"),
    "max_energy_error": ("stop", "max_energy_error"),
}


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True, strict=True, allow_inf_nan=False)


Length = Annotated[float, Field(ge=MIN_LENGTH, le=MAX_LENGTH)]


class ScenarioInfo(Strict):
    name: str = Field("", description="A name for the outputs.")
    seed: int = Field(0, ge=0, le=2**63 - 1, description="Seed of the random generators (sample.generator = 'random_packing', 'compacted'; [dispersion]).")


class SampleSection(Strict, CompactedKeys):  # CompactedKeys: the keys of generator 'compacted' (genesis.py)
    generator: Literal["delenne2002", "triangular_rows", "random_packing", "file", "compacted"] = Field(
        "delenne2002", description="How the grains are made: the paper's sample, rows of tangent discs, a random "
                                   "polydisperse packing by sequential deposition, a file, or a compacted sample (docs/material-tests.md).")
    count: int = Field(1000, ge=1, le=MAX_GRAINS, description=f"random_packing: number of discs (at most {MAX_GRAINS:.0e}).")
    radius_min: Length = Field(0.002, description="random_packing, compacted: smallest radius (m); random_packing: radii uniform up to radius.")
    width: Optional[Length] = Field(None, description="random_packing: width of the deposition box (m), default about square; compacted, rectangle: width (m).")
    defect: Optional[Union[int, list[int]]] = Field(None, description="delenne2002: disc number(s) removed (1-33).")
    rows: Optional[Annotated[list[Annotated[int, Field(ge=1, le=100_000)]], Field(min_length=1, max_length=100_000)]] = Field(
        None, description="delenne2002, triangular_rows: discs per row, bottom to top (default 6, 5, 6, 5, 6, 5).")
    radius: Length = Field(0.004, description="delenne2002, triangular_rows: disc radius; random_packing, compacted: largest radius (m).")
    grains: Optional[str] = Field(None, description="file: CSV of grains, columns id,x_m,y_m,radius_m[,material] "
                                                    "(path relative to the scenario file), or a folder written by "
                                                    "`grainlink sample` (its grains.csv, bonds.csv and sample.json's "
                                                    "tolerances and length).")
    bonds: str = Field("contacts", description="'contacts' (bond every pair within gap_tolerance), 'none', or a CSV "
                                               "of bonds with columns id,grain_i,grain_j and optionally strength_factor, stiffness_factor (each pair within gap_tolerance).")
    gap_tolerance: float = Field(1e-9, ge=0, le=MAX_LENGTH, description="Gap within which tangent discs are bonded (m).")
    overlap_tolerance: float = Field(1e-6, ge=0, le=MAX_LENGTH, description="Largest initial overlap of two grains (m).")
    length: float = engine_field("length")
    material: int = Field(0, ge=0, le=2**31, description="Material index of the grains (a file's column overrides it).")

    @model_validator(mode="after")
    def _needs_file(self) -> SampleSection:
        if self.generator == "file" and not self.grains:
            raise ValueError("generator 'file' needs sample.grains, the path of a grains CSV")
        return self


class MaterialEntry(Strict):
    name: str = engine_field("materials.name")
    density: float = engine_field("materials.density")


class FrictionPair(Strict):
    materials: list[Annotated[int, Field(**engine_bounds("friction.pairs.materials"), le=2**31)]] = engine_field(
        "friction.pairs.materials")
    coefficient: float = engine_field("friction.pairs.coefficient")


class FrictionSection(Strict):
    default: float = engine_field("friction.default")
    pairs: list[FrictionPair] = Field(default_factory=list, description=engine_doc("friction.pairs") + " Each pair once.")


class PlatenEntry(Strict):
    side: Optional[Literal["bottom", "top", "left", "right"]] = Field(
        None, description="Place the platen touching the sample on this side (or give point and normal, not both).")
    point: Optional[Vec] = Field(None, description="A point of the platen's surface (m).")
    normal: Optional[Vec] = Field(None, description="Normal pointing into the sample (any length > 0).")
    velocity: Vec = Field([0.0, 0.0], description="Prescribed velocity (m/s), with control 'velocity'.")
    material: int = Field(0, ge=0, le=2**31, description="Material index.")
    control: Literal["velocity", "force"] = Field("velocity", description="Velocity control, or a force servo.")
    force: Optional[float] = Field(None, gt=0, description="control 'force': target compressive force (N), > 0.")
    gain: float = Field(1e-6, gt=0, description="control 'force': servo gain (m/s per N).")
    max_speed: float = Field(0.05, gt=0, description="control 'force': largest platen speed (m/s).")

    @model_validator(mode="after")
    def _placed(self) -> PlatenEntry:
        if self.side is not None and (self.point is not None or self.normal is not None):
            raise ValueError("a platen is placed by side, or by point and normal, not both")
        if self.side is None and (self.point is None or self.normal is None):
            raise ValueError("a platen needs a side, or a point and a normal")
        if self.normal is not None and not np.hypot(self.normal[0], self.normal[1]) > 0:
            raise ValueError("the normal must have a length > 0")
        if self.control == "force" and self.force is None:
            raise ValueError("control 'force' needs force, the target compressive force (N)")
        if self.control == "velocity" and self.force is not None:
            raise ValueError("force is the target of control 'force'; this platen has control 'velocity'")
        return self


class DrivenEntry(Strict):
    ids: list[Annotated[int, Field(ge=0, le=2**64 - 1)]] = Field(..., min_length=1, description="Grain ids driven.")
    velocity: Vec = Field([0.0, 0.0], description="Prescribed velocity (m/s).")
    angular_velocity: float = Field(0.0, description="Prescribed angular velocity (rad/s).")
    translation: bool = Field(True, description="Drive the translation.")
    rotation: bool = Field(True, description="Drive the rotation.")


class LoadingSection(Strict):
    gravity: Vec = engine_field("gravity")


class TimeSection(Strict):
    dt: Union[Annotated[float, Field(**engine_bounds("dt"))], Literal["auto"]] = Field(
        "auto", description=engine_doc("dt") + " 'auto': unset.")
    dt_fraction: float = engine_field("dt_fraction")
    threads: int = Field(1, ge=0, le=1024, description="Threads; 0: one per core (results are bitwise the same for any number).")


class DampingSection(Strict):
    local_damping: float = engine_field("local_damping")


class SpeedSection(Strict):
    skin_fraction: float = engine_field("skin_fraction")
    sort_interval: int = engine_field("sort_interval", le=MAX_STEPS)


class StopSection(Strict):
    duration: Optional[float] = Field(None, gt=0, description="Stop at this simulated time (s).")
    max_steps: int = Field(10_000_000, ge=1, le=MAX_STEPS, description="Stop after this many steps.")
    platen: Optional[int] = Field(None, ge=0, le=2**31, description="The platen watched by platen_travel and force_drop "
                                                                    "(default: the last platen).")
    platen_travel: Optional[float] = Field(None, gt=0, description="Stop when the watched platen has travelled this far (m); needs a platen.")
    force_drop: Optional[float] = Field(None, gt=0, lt=1, description="Stop when, after a rupture, the watched platen's "
                                                                      "force falls below this fraction of its peak; needs a platen.")
    broken_bonds: Optional[int] = Field(None, ge=1, le=2**63 - 1, description="Stop once this many bonds have broken.")
    max_energy_error: float = engine_field("max_energy_error")


class OutputSection(Strict):
    every: int = Field(1000, ge=1, le=MAX_STEPS, description="Steps between two rows of series.csv (and checks of the stop conditions).")
    snapshots: int = Field(0, ge=0, le=MAX_STEPS, description="Steps between two VTK snapshots; 0 writes only the last one.")
    vtk: bool = Field(True, description="Write VTK snapshots (grains and bonds) for ParaView.")
    events: bool = Field(True, description="Write events.csv.")
    state: bool = Field(True, description="Write the restart file state.json at the end.")
    flush_seconds: float = Field(2.0, gt=0, description="Wall time between two rewrites of series.csv and events.csv (s).")


def _test_setting(name: str) -> tuple[Any, Any]:
    """A [test] key: the bounds, default and meaning of TestSettings' own
    (material_settings.BOUNDS, the one declaration)."""
    bounds, doc = BOUNDS[name]
    default = TestSettings.__dataclass_fields__[name].default
    kind = Annotated[float, Field(**bounds)]
    return (Optional[kind] if default is None else kind), Field(default, description=doc)


#: The [test] table: the material test a scenario runs on its [sample]
#: (docs/material-tests.md); its keys are the names of ``grainlink test``'s
#: options and of TestSettings' fields.
if TYPE_CHECKING:
    # What create_model makes below, declared for type checkers
    # (python/tests/test_typing.py checks the fields against it).
    class TestSection(Strict):
        kind: Literal["ucs", "tension", "brazilian", "biaxial"]
        confining: list[float]
        strain_rate: float | None
        platen_friction: float
        grain_friction: float
        local_damping: float
        post_peak_fraction: float
        max_strain: float
        band: float | None
        servo_gain_fraction: float
        check_rate: bool
        movie: bool
else:
    TestSection = create_model(
        "TestSection", __base__=Strict,
        kind=(Literal[TESTS], Field(description="The test: ucs, tension, brazilian or biaxial (`grainlink test KIND`).")),
        confining=(Annotated[list[Annotated[float, Field(ge=0)]], Field(min_length=1)],
                   Field(list(DEFAULT_CONFINING), description="biaxial: the lateral stresses (Pa, compression positive), "
                                                              "one test each, each once.")),
        **{name: _test_setting(name) for name in BOUNDS},
        check_rate=(bool, Field(False, description="Run again at half the strain rate and report the change of the strength "
                                                   "(summary.json rate_check).")),
        movie=(bool, Field(False, description="Also write movie.mp4 of the test.")),
    )


class ScenarioModel(Strict):
    scenario: ScenarioInfo = Field(default_factory=ScenarioInfo)
    sample: SampleSection = Field(default_factory=SampleSection)
    materials: list[MaterialEntry] = Field(default_factory=lambda: [MaterialEntry()], min_length=1, max_length=1024)
    friction: FrictionSection = Field(default_factory=FrictionSection)
    bond_law: dict[str, Any] = Field(default_factory=lambda: {"type": engine_default("bond_law")["type"]})
    criterion: dict[str, Any] = Field(default_factory=lambda: {"type": engine_default("criterion")["type"]})
    contact_law: dict[str, Any] = Field(default_factory=lambda: {"type": engine_default("contact_law")["type"]})
    platens: list[PlatenEntry] = Field(default_factory=list)
    driven: list[DrivenEntry] = Field(default_factory=list)
    loading: LoadingSection = Field(default_factory=LoadingSection)
    time: TimeSection = Field(default_factory=TimeSection)
    damping: DampingSection = Field(default_factory=DampingSection)
    speed: SpeedSection = Field(default_factory=SpeedSection)
    stop: StopSection = Field(default_factory=StopSection)
    output: OutputSection = Field(default_factory=OutputSection)
    dispersion: Optional[DispersionSection] = Field(None, description="Per-bond strength factors (docs/material-tests.md#bond-dispersion).")
    test: Optional[TestSection] = Field(None, description="A material test on the sample instead of the platens, "
                                                          "loading and stops of the sections above (docs/material-tests.md).")


def dotted(loc: tuple[Any, ...]) -> str:
    """A key path in the scenario's dotted form: ``platens.1.velocity``."""
    return ".".join(str(p) for p in loc)


def _walk(loc: tuple[Any, ...]) -> tuple[tuple[Any, ...], type[BaseModel] | None]:
    """The part of a pydantic error location that names scenario keys (union
    members' tags left out), and the model that holds its last key."""
    model: Any = ScenarioModel
    keys: list[Any] = []
    for part in loc:
        if isinstance(part, int):
            keys.append(part)
            continue
        fields = model.model_fields if isinstance(model, type) and issubclass(model, BaseModel) else {}
        if part not in fields:
            if model is None or not fields:
                continue  # a union member's tag, or inside a dict of law parameters
            keys.append(part)  # an unknown key
            break
        keys.append(part)
        ann = fields[part].annotation
        args = [ann, *getattr(ann, "__args__", ())]
        for a in list(args):
            args += list(getattr(a, "__args__", ()))
        model = next((a for a in args if isinstance(a, type) and issubclass(a, BaseModel)), None)
    return tuple(keys), model


def _explain(e: ValidationError) -> str:
    err = e.errors()[0]
    loc, model = _walk(tuple(err["loc"]))
    path = dotted(loc) or "(the top level)"
    if err["type"] == "extra_forbidden":
        parent, _ = _walk(tuple(err["loc"])[:-1])
        holder = _walk(parent)[1] if parent else ScenarioModel
        names = list(holder.model_fields) if holder is not None else []
        near = difflib.get_close_matches(str(loc[-1]), names, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        return f"invalid scenario key {path}: unknown key{hint} (expected one of {', '.join(names)})"
    value = err.get("input")
    shown = repr(value) if not isinstance(value, (dict, list)) or len(repr(value)) < 120 else type(value).__name__
    if err["type"] == "value_error":
        return f"invalid scenario key {path}: {err['msg'].removeprefix('Value error, ')}"
    return f"invalid scenario key {path}: got {shown}, expected {_expected(err)}"


def _expected(err: ErrorDetails) -> str:
    """What a pydantic error expected, in words."""
    ctx = err.get("ctx") or {}
    words: dict[str, Callable[[], str]] = {
        "less_than_equal": lambda: f"a value ≤ {ctx.get('le')}",
        "less_than": lambda: f"a value < {ctx.get('lt')}",
        "greater_than": lambda: f"a value > {ctx.get('gt')}",
        "greater_than_equal": lambda: f"a value ≥ {ctx.get('ge')}",
        "finite_number": lambda: "a finite number (NaN and infinities are refused)",
        "int_type": lambda: "an integer (a string is not a number)",
        "int_from_float": lambda: "an integer",
        "float_type": lambda: "a number (a string is not a number)",
        "bool_type": lambda: "true or false (a string or a number is not a boolean)",
        "string_type": lambda: "a string",
        "list_type": lambda: "an array",
        "dict_type": lambda: "a table",
        "model_type": lambda: "a table",
        "model_attributes_type": lambda: "a table",
        "too_short": lambda: f"at least {ctx.get('min_length')} item(s)",
        "too_long": lambda: f"at most {ctx.get('max_length')} item(s)",
        "missing": lambda: "this required key",
    }
    if err["type"] in words:
        return words[err["type"]]()
    msg: str = err["msg"].removeprefix("Input should be ")
    return msg[0].lower() + msg[1:]


def _read_csv(path: Path, key: str, columns: list[str]) -> list[dict[str, Any]]:
    """The rows of a CSV file as dicts, every row with every column."""
    text = read_text(path, f"scenario key {key}")
    reader = csv.DictReader(io.StringIO(text, newline=""))
    rows = []
    try:
        if reader.fieldnames is None:
            raise InputError(f"invalid scenario key {key}: {path} is empty, expected a header line with {','.join(columns)}")
        missing = [c for c in columns if c not in reader.fieldnames]
        if missing:
            raise InputError(f"invalid scenario key {key}: {path} lacks the columns {missing} (has {list(reader.fieldnames)})")
        for r in reader:
            line = reader.line_num
            if None in r or any(r.get(c) is None for c in reader.fieldnames):
                raise InputError(f"invalid scenario key {key}: {path} line {line} has {len([v for v in r.values() if v is not None])} "
                                 f"values, expected {len(reader.fieldnames)} (one per column of the header)")
            r["__line__"] = line
            rows.append(r)
    except csv.Error as e:
        raise InputError(f"invalid scenario key {key}: {path} line {reader.line_num} is not CSV ({e})") from None
    if not rows:
        raise InputError(f"invalid scenario key {key}: {path} has no data rows")
    return rows


def _csv_number(path: Path, key: str, row: dict[str, Any], column: str, kind: Callable[[str], float], low: float | None = None) -> float:
    """One value of a CSV row, converted, with a message naming the file, line and column."""
    text = (row.get(column) or "").strip()
    try:
        value = kind(text)
    except ValueError:
        what = "an integer" if kind is int else "a number"
        raise InputError(f"invalid scenario key {key}: {path} line {row['__line__']}, column {column}: got {text!r}, expected {what}") from None
    if kind is float and not np.isfinite(value):
        raise InputError(f"invalid scenario key {key}: {path} line {row['__line__']}, column {column}: got {text!r}, expected a finite number")
    if low is not None and value < low:
        raise InputError(f"invalid scenario key {key}: {path} line {row['__line__']}, column {column}: got {text!r}, expected a value ≥ {low}")
    if kind is int and value > 2**63:
        raise InputError(f"invalid scenario key {key}: {path} line {row['__line__']}, column {column}: got {text!r}, expected an integer below 2^63")
    return value
class Scenario:
    """A validated scenario: ``Scenario.load(path)``, then ``run(out)``."""

    def __init__(self, model: ScenarioModel, base: Path, source: str = "") -> None:
        self.model = model
        self.base = base
        self.source = source
        self.bond_law = laws.from_dict("bond_law", model.bond_law)
        self.criterion = laws.from_dict("criterion", model.criterion)
        self.contact_law = laws.from_dict("contact_law", model.contact_law)
        if model.test is not None:  # a material test (material_scenario.py): its own platens, loading and outputs
            from grainlink import material_scenario

            material_scenario.refuse_sections(self)
            if "contact_law" not in model.model_fields_set:
                self.contact_law = laws.CundallStrack()  # the tests' default, elastic–frictional
        self._read_folder()
        self._check_indices()
        self.sample = self._build_sample()
        if model.test is not None:
            material_scenario.check_test_scenario(self)
            self.platen_list = []
            self._check_geometry()
            return
        self.platen_list = self._build_platens()
        # Building the engine checks every grain (radius, coordinates), the laws and dt.
        self._prepared = self.simulation()
        self._check_geometry()

    @classmethod
    def load(cls, path: str | Path) -> "Scenario":
        path = Path(path)
        data = read_toml(path, "scenario")
        if not data:
            raise InputError(f"invalid scenario {path}: the file holds no key, expected at least a [sample] table "
                             "(see docs/scenario.md and examples/)")
        return cls.from_dict(data, path.parent, str(path))

    @classmethod
    def from_dict(cls, data: dict[str, Any], base: str | Path = ".", source: str = "") -> "Scenario":
        try:
            model = ScenarioModel.model_validate(data)
        except ValidationError as e:
            raise InputError(_explain(e)) from None
        return cls(model, Path(base), source)

    def _read_folder(self) -> None:
        """generator 'file' with sample.grains a folder written by ``grainlink
        sample``: its grains.csv, bonds.csv and, unless the file gives them,
        the gap tolerance, length and overlap tolerance of its sample.json
        (genesis.folder_keys), set as the scenario's own keys."""
        s = self.model.sample
        if s.generator != "file" or s.grains is None or not (self.base / s.grains).is_dir():
            return
        from grainlink.genesis import folder_keys

        folder = Path(s.grains)
        _, keys = folder_keys(self.base / folder, "scenario key sample.grains")
        for k, v in keys.items():
            if k in ("grains", "bonds"):
                if k == "grains" or "bonds" not in s.model_fields_set:
                    setattr(s, k, v if v == "none" else str(folder / Path(v).name))
            elif k not in s.model_fields_set:
                setattr(s, k, v)

    def _check_indices(self) -> None:
        """What a key can only be checked against another: material indices,
        friction pairs given twice, the watched platen."""
        m = self.model
        n_mat = len(m.materials)
        for k, p in enumerate(m.platens):
            if p.material >= n_mat:
                raise InputError(f"invalid scenario key platens.{k}.material: got {p.material}, expected an index below {n_mat} "
                                 f"(the number of [[materials]])")
        seen: dict[tuple[int, int], int] = {}
        for k, pair in enumerate(m.friction.pairs):
            for x in pair.materials:
                if x >= n_mat:
                    raise InputError(f"invalid scenario key friction.pairs.{k}.materials: got {x}, expected an index below {n_mat}")
            key = (min(pair.materials), max(pair.materials))
            if key in seen:
                raise InputError(f"invalid scenario key friction.pairs.{k}.materials: the pair {list(key)} is already given by "
                                 f"friction.pairs.{seen[key]}, expected each pair of materials once")
            seen[key] = k
        if m.sample.generator == "random_packing" and m.sample.radius_min > m.sample.radius:
            raise InputError(f"invalid scenario key sample.radius_min: got {m.sample.radius_min}, expected at most sample.radius = {m.sample.radius}")
        st, n = m.stop, len(m.platens)
        needs = [k for k in ("platen_travel", "force_drop") if getattr(st, k) is not None]
        if st.platen is not None and st.platen >= max(n, 1):
            raise InputError(f"invalid scenario key stop.platen: got {st.platen}, expected a platen index below {n}" if n else
                             f"invalid scenario key stop.platen: got {st.platen}, but the scenario has no [[platens]]")
        if needs and n == 0:
            raise InputError(f"invalid scenario key stop.{needs[0]}: it watches a platen, but the scenario has no [[platens]] "
                             "(a run without platens stops by stop.duration, stop.max_steps or stop.broken_bonds)")

    @property
    def watched_platen(self) -> int | None:
        """The platen that stop.platen_travel and stop.force_drop watch (None without platens)."""
        n = len(self.model.platens)
        if n == 0:
            return None
        return self.model.stop.platen if self.model.stop.platen is not None else n - 1

    def resolved(self) -> dict[str, Any]:
        """The scenario with every default filled in (laws included)."""
        d = self.model.model_dump(mode="json")
        d["bond_law"] = self.bond_law.to_dict()
        d["criterion"] = self.criterion.to_dict()
        d["contact_law"] = self.contact_law.to_dict()
        if d.get("dispersion") is None:  # absent: the digests of uniform runs stay as they were
            d.pop("dispersion", None)
        if d.get("test") is None:  # likewise
            d.pop("test", None)
        else:  # a material test: only the sections it reads
            from grainlink.material_scenario import NOT_IN_A_TEST, ONLY_FOR

            for section in NOT_IN_A_TEST:
                d.pop(section, None)
            for key, kind in ONLY_FOR.items():  # confining for biaxial only, …: not a key of another test
                if d["test"]["kind"] != kind:
                    d["test"].pop(key, None)
            d["time"] = {"threads": d["time"]["threads"]}
        return d

    # -- building ---------------------------------------------------------------
    def _build_sample(self) -> Sample:
        from grainlink import samples

        s = self.model.sample
        if s.generator == "delenne2002":
            kw: dict[str, Any] = {"rows": s.rows} if s.rows else {}
            try:
                sample = samples.delenne2002(s.defect, radius=s.radius, gap_tolerance=s.gap_tolerance, **kw)
            except InputError as e:
                raise InputError(f"invalid scenario key sample.{str(e).removeprefix('invalid ')}") from None
        elif s.generator == "random_packing":
            sample = samples.random_packing(s.count, s.radius_min, s.radius, s.width, self.model.scenario.seed,
                                            bonded=s.bonds != "none", gap_tolerance=s.gap_tolerance)
        elif s.generator == "compacted":
            from grainlink import genesis

            sample = genesis.build(s, self.model.scenario.seed, self.base)
        elif s.generator == "triangular_rows":
            centres, ids = samples.triangular_rows(s.rows or samples.DELENNE2002_ROWS, s.radius)
            sample = Sample.from_arrays(centres, np.full(len(ids), s.radius), ids=ids, bonds="contacts", gap_tolerance=s.gap_tolerance)
        else:
            sample = self._sample_from_files()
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
                    raise InputError(f"invalid scenario key driven.{k}.ids: grain id {gid} is not in the sample")
                r = rows[0]
                sample.fixed_translation[r] |= d.translation
                sample.fixed_rotation[r] |= d.rotation
                if d.translation:
                    sample.velocities[r] = d.velocity
                if d.rotation:
                    sample.angular_velocities[r] = d.angular_velocity
        law = self.model.bond_law.get("type") or engine_default("bond_law")["type"]  # the sample alone may be built (genesis)
        dispersion.apply(self.model.dispersion, sample, self.model.scenario.seed, law)
        return sample

    def _sample_from_files(self) -> Sample:
        """The grains (and bonds) of sample.grains (and sample.bonds), every
        value checked: ids integers ≥ 0 and unique, coordinates finite, radii
        > 0, explicit bonds between grains of the file within the gap tolerance."""
        s = self.model.sample
        assert s.grains is not None  # SampleSection._needs_file requires it
        path = self.base / s.grains
        rows = _read_csv(path, "sample.grains", ["id", "x_m", "y_m", "radius_m"])
        num = _csv_number
        ids = np.array([num(path, "sample.grains", r, "id", int, 0) for r in rows], dtype=np.uint64)
        pos = np.array([(num(path, "sample.grains", r, "x_m", float), num(path, "sample.grains", r, "y_m", float)) for r in rows])
        rad = np.array([num(path, "sample.grains", r, "radius_m", float) for r in rows])
        for r, g, x in zip(rows, ids.tolist(), rad.tolist()):
            if not MIN_LENGTH <= x <= MAX_LENGTH:
                raise InputError(f"invalid scenario key sample.grains: {path} line {r['__line__']}: radius of grain id {g}: got {x!r}, "
                                 f"expected a radius from {MIN_LENGTH:g} to {MAX_LENGTH:g} m")
        for r, g, (x, y) in zip(rows, ids.tolist(), pos.tolist()):
            if max(abs(x), abs(y)) > MAX_LENGTH:
                raise InputError(f"invalid scenario key sample.grains: {path} line {r['__line__']}: centre of grain id {g}: "
                                 f"got ({x!r}, {y!r}), expected coordinates within ±{MAX_LENGTH:g} m")
        mat = np.array([num(path, "sample.grains", r, "material", int, 0) if (r.get("material") or "").strip() else s.material
                        for r in rows])
        uniq, counts = np.unique(ids, return_counts=True)
        if len(uniq) != len(ids):
            dup = int(uniq[np.argmax(counts > 1)])
            raise InputError(f"invalid scenario key sample.grains: {path} gives grain id {dup} more than once, expected unique ids")
        if s.bonds == "contacts":
            return Sample.from_arrays(pos, rad, ids=ids, bonds="contacts", gap_tolerance=s.gap_tolerance, materials=mat)
        if s.bonds == "none":
            return Sample.from_arrays(pos, rad, ids=ids, bonds=None, gap_tolerance=s.gap_tolerance, materials=mat)
        bpath = self.base / s.bonds
        brows = _read_csv(bpath, "sample.bonds", ["id", "grain_i", "grain_j"])
        bonds = np.array([(num(bpath, "sample.bonds", r, "id", int, 0), num(bpath, "sample.bonds", r, "grain_i", int, 0),
                           num(bpath, "sample.bonds", r, "grain_j", int, 0)) for r in brows], dtype=np.uint64)
        slot = {int(g): k for k, g in enumerate(ids)}
        seen: set[int] = set()
        for r, (b, i, j) in zip(brows, bonds.tolist()):
            where = f"{bpath} line {r['__line__']}"
            if b in seen:
                raise InputError(f"invalid scenario key sample.bonds: {where}: bond id {b} is given twice, expected unique ids")
            seen.add(b)
            for g in (i, j):
                if g not in slot:
                    raise InputError(f"invalid scenario key sample.bonds: {where}: grain id {g} is not in {path}")
            if i == j:
                raise InputError(f"invalid scenario key sample.bonds: {where}: bond {b} joins grain {i} to itself, expected two grains")
            a, c = slot[i], slot[j]
            gap = float(np.hypot(*(pos[c] - pos[a])) - rad[a] - rad[c])
            if gap > s.gap_tolerance:
                raise InputError(f"invalid scenario key sample.bonds: {where}: bond {b} joins grains {i} and {j}, {gap:.3e} m apart; "
                                 f"expected a gap within sample.gap_tolerance = {s.gap_tolerance:g} m (a bond is made at a contact)")
        return Sample.from_arrays(pos, rad, ids=ids, bonds=bonds, gap_tolerance=s.gap_tolerance, materials=mat,
                                  **dispersion.csv_factors(bpath, brows, num))

    def _build_platens(self) -> list[Platen]:
        pos, rad = self.sample.positions, self.sample.radii
        box = {"bottom": ((0.0, float(np.min(pos[:, 1] - rad))), (0.0, 1.0)),
               "top": ((0.0, float(np.max(pos[:, 1] + rad))), (0.0, -1.0)),
               "left": ((float(np.min(pos[:, 0] - rad)), 0.0), (1.0, 0.0)),
               "right": ((float(np.max(pos[:, 0] + rad)), 0.0), (-1.0, 0.0))}
        out = []
        for p in self.model.platens:
            if p.side:
                point, normal = box[p.side]
            else:
                assert p.point is not None and p.normal is not None  # PlatenEntry._placed requires them without a side
                point, normal = (p.point[0], p.point[1]), (p.normal[0], p.normal[1])
            control: dict[str, Any] = {"type": "velocity"} if p.control == "velocity" else {
                "type": "force", "target": p.force, "gain": p.gain, "max_speed": p.max_speed}
            out.append(Platen(point=point, normal=normal, velocity=(p.velocity[0], p.velocity[1]), material=p.material, control=control))
        return out

    def _check_geometry(self) -> None:
        """Overlaps beyond the tolerance and grains beyond a platen, before anything runs."""
        from grainlink import _core

        s = self.sample
        tol = self.model.sample.overlap_tolerance
        if self.model.sample.generator == "compacted":  # its overlaps are the compaction's, all bonded (genesis.py)
            assert isinstance(s, CompactedSample) and s.report is not None  # genesis.build made it
            tol = max(tol, s.report["largest_overlap_m"])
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

    def simulation(self, threads: int | None = None) -> Simulation:
        """A new engine for this scenario (the one built by the checks, the first time)."""
        from grainlink.simulation import Simulation

        prepared: Simulation | None = self.__dict__.pop("_prepared", None)
        if prepared is not None and (threads or self.model.time.threads) == self.model.time.threads:
            return prepared
        return Simulation(self.sample, platens=self.platen_list, threads=threads or self.model.time.threads, **self.engine_config())

    def engine_config(self) -> dict[str, Any]:
        """The engine's parameters of this scenario, by the engine's names
        (``ENGINE_KEYS``), as :class:`~grainlink.simulation.Simulation` takes them."""
        m = self.model
        config = {}
        for key, where in ENGINE_KEYS.items():
            node: Any = m
            for part in where:
                node = getattr(node, part)
            config[key] = node
        pairs: dict[Any, float] = {(p.materials[0], p.materials[1]): p.coefficient for p in m.friction.pairs}
        pairs["default"] = m.friction.default
        config.update(bond_law=self.bond_law, criterion=self.criterion, contact_law=self.contact_law,
                      materials=[Material(x.name, x.density) for x in m.materials], friction=pairs,
                      dt=None if m.time.dt == "auto" else m.time.dt)
        return config

    def run(self, out: str | Path, restart: str | Path | None = None, progress: bool = False, threads: int | None = None,
            overwrite: bool = False) -> Results | TestResult:
        """Runs the scenario into ``out`` (see docs/scenario.md for the files
        and the rules of the output folder: a folder that holds files is
        refused unless ``overwrite``, or a restart into its own folder) and
        returns its :class:`grainlink.results.Results`; a scenario with a
        [test] table runs its material test (docs/material-tests.md) and
        returns its :class:`~grainlink.material_settings.TestResult`."""
        if self.model.test is not None:
            from grainlink.material_scenario import run_test_scenario

            if restart is not None:
                raise InputError("invalid restart: a scenario with a [test] table runs whole, from its sample (no state.json)")
            return run_test_scenario(self, out, overwrite=overwrite, threads=threads)[0]
        from grainlink.runner import run_scenario

        return run_scenario(self, Path(out), restart=None if restart is None else Path(restart), progress=progress, threads=threads,
                            overwrite=overwrite)
