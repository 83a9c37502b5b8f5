"""Inverse calibration: parameters of a scenario (bond law, criterion, any
numeric dotted key) fitted to measured macroscopic curves, with their
uncertainty. ``grainlink fit SPEC.toml --out DIR`` and ``gl.Fit``; the file,
the methods and the outputs are in docs/calibration.md.

This module reads and checks the spec (everything is refused before any
run, naming the key); :mod:`grainlink.fit_runs` evaluates points (runs of
the base scenario), :mod:`grainlink.fit_methods` proposes them (the
iterative Bayesian filter, Gaussian-process optimisation) and
:mod:`grainlink.fit_outputs` writes the results."""

from __future__ import annotations

import csv
import difflib
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Literal, Optional, TypeGuard, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from grainlink._core import InputError
from grainlink.inputs import read_text, read_toml
from grainlink.scenario import _expected

if TYPE_CHECKING:
    from distributed import Client
    from numpy.typing import ArrayLike

    from grainlink.fit_methods import FitResult
    from grainlink.fit_runs import Evaluator

METHODS = ("bayesian_filter", "gaussian_process")
PRIORS = ("uniform", "loguniform", "lognormal")
#: A lognormal prior without bounds is truncated at median·exp(±LOGNORMAL_SPAN·sigma).
LOGNORMAL_SPAN = 3.0
#: The fewest points of an iteration of the filter by default.
MIN_PER_ITERATION = 24


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, validate_default=True)


class MeasuredSpec(_Strict):
    curve: str = Field(..., description="CSV file of the measured curve (path relative to the spec file).")
    x: str = Field(..., description="Column of the measured file holding x (e.g. displacement_m).")
    y: str = Field(..., description="Column of the measured file holding y (e.g. force_N).")
    simulated_x: str = Field(..., description="Column of the simulation's series.csv (curve.csv for a material test) compared with x.")
    simulated_y: str = Field(..., description="Column of the simulation's series.csv (curve.csv for a material test) compared with y.")
    noise: float = Field(0.02, gt=0, le=10, description="Standard deviation of the measurement, as a fraction of the "
                                                        "largest |y| compared.")
    until: Union[Literal["peak", "all"], float] = Field("peak", description="Compare from x = 0 to the measured peak "
                                                                            "of y, to the end, or to this x.")
    set: dict[str, Any] = Field(default_factory=dict, description="Scenario keys that differ for this test.")
    name: str = Field("", description="A name for the outputs (default: the curve's file name).")


class FitSection(_Strict):
    base: Optional[str] = Field(None, description="The base scenario (path relative to the spec file); or test and sample.")
    test: Optional[str] = Field(None, description="A material test as the base (ucs, tension, brazilian, biaxial; "
                                                  "its curve.csv columns are the simulated ones), with sample.")
    sample: Optional[str] = Field(None, description="test: a SAMPLE.toml or a folder written by grainlink sample.")
    material: Optional[str] = Field(None, description="test: a material file (default: the paper's material).")
    budget: int = Field(200, ge=4, le=100_000, description="At most this many simulations (a parameter point "
                                                           "costs one per measured test).")
    method: Literal["bayesian_filter", "gaussian_process"] = Field("bayesian_filter", description="The method.")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="Seed of the designs and resamplings.")
    per_iteration: Optional[int] = Field(None, ge=4, le=100_000, description="bayesian_filter: points per iteration "
                                         "(default max(24, 8·d) for d parameters).")
    target_ess: float = Field(0.3, gt=0, le=1, description="bayesian_filter: target effective sample size, as a "
                                                           "fraction of the points of an iteration.")
    linearised_proposal: bool = Field(True, description="bayesian_filter: draw half of each iteration's points "
                                      "from the Gauss–Newton posterior of the curves linearised about the weighted runs "
                                      "(false: GrainLearning's filter as it is).")
    simulator_scatter: bool = Field(True, description="bayesian_filter: measure the simulator's own scatter at each "
                                    "measured point (4(d + 1) runs within ±0.1% of the best run) and add it to the "
                                    "measurement's variance, σ_i² = σ² + 2 s_i² (false: the measurement's σ alone).")
    estimate: Literal["mean", "map"] = Field("mean", description="What material.toml holds: the posterior mean or "
                                                                 "the maximum a posteriori.")
    measured: list[MeasuredSpec] = Field(..., min_length=1, description="The measured tests, fitted jointly.")


def _explain(e: ValidationError) -> str:
    err = e.errors()[0]
    loc = [str(p) for p in err["loc"] if not str(p).startswith(("literal[", "float", "function"))]
    path = ".".join(["fit", *loc])
    if err["type"] == "extra_forbidden":
        holder = MeasuredSpec if "measured" in loc else FitSection
        names = list(holder.model_fields)
        near = difflib.get_close_matches(loc[-1], names, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        return f"invalid fit spec key {path}: unknown key{hint} (expected one of {', '.join(names)})"
    value = err.get("input")
    shown = repr(value) if not isinstance(value, (dict, list)) or len(repr(value)) < 120 else type(value).__name__
    if err["type"].startswith("literal"):
        return f"invalid fit spec key {path}: got {shown}, expected {err['msg'].removeprefix('Input should be ')}"
    return f"invalid fit spec key {path}: got {shown}, expected {_expected(err)}"


@dataclass
class Prior:
    """The prior of one parameter, over [low, high] (its support). The
    methods work in the normalised coordinate u in [0, 1]: linear in x for
    ``uniform``, linear in ln x for ``loguniform`` and ``lognormal``."""

    key: str
    kind: str
    low: float
    high: float
    median: float | None = None
    sigma: float | None = None

    @property
    def log(self) -> bool:
        return self.kind != "uniform"

    def to_unit(self, values: ArrayLike) -> np.ndarray:
        x = np.asarray(values, dtype=np.float64)
        if self.log:
            return (np.log(x) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (x - self.low) / (self.high - self.low)

    def from_unit(self, units: ArrayLike) -> np.ndarray:
        u = np.asarray(units, dtype=np.float64)
        if self.log:
            return np.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)

    def log_density_unit(self, u: ArrayLike) -> np.ndarray:
        """ln of the prior's density in u (up to a constant): 0 for the flat
        priors, the lognormal's Gaussian in ln x otherwise; −inf outside [0, 1]."""
        u = np.asarray(u, dtype=float)
        inside = (u >= 0) & (u <= 1)
        if self.kind != "lognormal":
            return np.where(inside, 0.0, -np.inf)
        assert self.median is not None and self.sigma is not None  # parse_prior sets them for a lognormal
        z = (np.log(self.from_unit(np.clip(u, 0, 1))) - math.log(self.median)) / self.sigma
        return np.where(inside, -0.5 * z * z, -np.inf)

    def unit_std(self) -> float:
        """Standard deviation of u under the prior (the spread identifiability is measured against)."""
        u = np.linspace(0, 1, 4001)
        w = np.exp(self.log_density_unit(u))
        w /= w.sum()
        m = float(w @ u)
        return float(np.sqrt(w @ (u - m) ** 2))

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"prior": self.kind, "bounds": [self.low, self.high]}
        if self.kind == "lognormal":
            d.update(median=self.median, sigma=self.sigma)
        return d


def _number(v: Any) -> TypeGuard[float]:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def parse_prior(key: str, value: Any) -> Prior:
    """``[low, high]`` (uniform), or a table ``{ prior = "uniform" |
    "loguniform", bounds = [low, high] }`` or ``{ prior = "lognormal",
    median = m, sigma = s [, bounds = [low, high]] }``."""
    where = f'invalid fit spec key parameters."{key}"'
    if isinstance(value, list):
        value = {"prior": "uniform", "bounds": value}
    if not isinstance(value, dict):
        raise InputError(f"{where}: got {value!r}, expected bounds [low, high] or a table {{ prior = ..., ... }}")
    kind = value.get("prior", "uniform")
    if kind not in PRIORS:
        raise InputError(f"{where}.prior: got {kind!r}, expected one of {', '.join(PRIORS)}")
    allowed = {"prior", "bounds"} | ({"median", "sigma"} if kind == "lognormal" else set())
    for k in value:
        if k not in allowed:
            raise InputError(f"{where}.{k}: unknown key for prior {kind!r} (expected {', '.join(sorted(allowed))})")
    median: float | None = None
    sigma: float | None = None
    if kind == "lognormal":
        for k in ("median", "sigma"):
            v = value.get(k)
            if not _number(v) or not math.isfinite(v) or v <= 0:
                raise InputError(f"{where}.{k}: got {v!r}, expected a finite number > 0")
        median, sigma = float(value["median"]), float(value["sigma"])
    bounds = value.get("bounds")
    if bounds is None and kind == "lognormal":
        assert median is not None and sigma is not None  # read above
        bounds = [median * math.exp(-LOGNORMAL_SPAN * sigma), median * math.exp(LOGNORMAL_SPAN * sigma)]
    if not isinstance(bounds, list) or len(bounds) != 2 or not all(_number(b) for b in bounds):
        raise InputError(f"{where}: bounds got {bounds!r}, expected two numbers [low, high]")
    low, high = (float(b) for b in bounds)
    if not (math.isfinite(low) and math.isfinite(high)):
        raise InputError(f"{where}: bounds got [{low!r}, {high!r}], expected finite numbers")
    if not low < high:
        raise InputError(f"{where}: bounds got [{low!r}, {high!r}], expected low < high")
    if kind != "uniform" and low <= 0:
        raise InputError(f"{where}: bounds got [{low!r}, {high!r}], expected low > 0 for a {kind} prior")
    if kind == "lognormal" and median is not None and not low < median < high:
        raise InputError(f"{where}.median: got {median!r}, expected a median within the bounds [{low!r}, {high!r}]")
    return Prior(key, kind, low, high, median, sigma)


@dataclass
class Measured:
    """A measured test: its curve cut to the compared range, and how to compare."""

    spec: MeasuredSpec
    name: str
    x: np.ndarray
    y: np.ndarray

    @property
    def sigma(self) -> float:
        """Standard deviation of a measured y (its unit): noise × the largest |y| compared."""
        return self.spec.noise * float(np.max(np.abs(self.y)))


def read_measured(spec: MeasuredSpec, base_dir: Path, index: int) -> Measured:
    """The measured curve of ``spec``: the named columns, every value a finite
    number, x from 0 to ``until``."""
    key = f"fit.measured.{index}.curve"
    path = base_dir / spec.curve
    text = read_text(path, f"fit spec key {key}")
    reader = csv.DictReader(io.StringIO(text, newline=""))
    cols = reader.fieldnames or []
    for name, col in (("x", spec.x), ("y", spec.y)):
        if col not in cols:
            raise InputError(f"invalid fit spec key fit.measured.{index}.{name}: {path} has no column {col!r} (has {cols})")
    xs: list[float] = []
    ys: list[float] = []
    for row in reader:
        for col, out in ((spec.x, xs), (spec.y, ys)):
            text = (row.get(col) or "").strip()
            try:
                v = float(text)
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise InputError(f"invalid fit spec key {key}: {path} line {reader.line_num}, column {col}: got {text!r}, "
                                 "expected a finite number")
            out.append(v)
    x, y = np.array(xs), np.array(ys)
    if len(x) < 3:
        raise InputError(f"invalid fit spec key {key}: {path} has {len(x)} data rows, expected at least 3")
    keep = x >= 0
    if spec.until == "peak":
        keep &= np.arange(len(x)) <= int(np.argmax(np.where(keep, y, -np.inf)))
    elif spec.until != "all":
        keep &= x <= float(spec.until)
    if keep.sum() < 3:
        raise InputError(f"invalid fit spec key fit.measured.{index}.until: got {spec.until!r}, which leaves "
                         f"{int(keep.sum())} points of {path} (x from 0 on), expected at least 3")
    if not np.max(np.abs(y[keep])) > 0:
        raise InputError(f"invalid fit spec key {key}: {path}: every compared {spec.y} is 0, expected a curve")
    return Measured(spec, spec.name or Path(spec.curve).stem, x[keep], y[keep])


@dataclass
class FitSpec:
    """A checked fit spec."""

    section: FitSection
    priors: list[Prior]
    measured: list[Measured]
    base_dir: Path
    source: str = ""
    raw: dict[str, Any] = field(default_factory=dict)

    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.priors]

    @property
    def base_path(self) -> Path | None:
        return None if self.section.base is None else self.base_dir / self.section.base

    @classmethod
    def load(cls, path: str | Path) -> "FitSpec":
        path = Path(path)
        data = read_toml(path, "fit spec")
        return cls.from_dict(data, path.parent, str(path))

    @classmethod
    def from_dict(cls, data: dict[str, Any], base_dir: str | Path = ".", source: str = "") -> "FitSpec":
        for k in data:
            if k not in ("fit", "parameters"):
                near = difflib.get_close_matches(k, ["fit", "parameters"], n=1)
                hint = f"; did you mean [{near[0]}]?" if near else ""
                raise InputError(f"invalid fit spec key {k}: unknown table{hint} (expected [fit] and [parameters])")
        if "fit" not in data:
            raise InputError("invalid fit spec: no [fit] table, expected [fit] with base, budget and [[fit.measured]]")
        try:
            section = FitSection.model_validate(data["fit"])
        except ValidationError as e:
            raise InputError(_explain(e)) from None
        params = data.get("parameters")
        if not isinstance(params, dict) or not params:
            raise InputError("invalid fit spec key parameters: expected a [parameters] table with at least one "
                             'parameter, e.g. "criterion.tensile_strength" = [500.0, 5000.0]')
        priors = [parse_prior(k, v) for k, v in params.items()]
        for i, m in enumerate(section.measured):
            for k, v in m.set.items():
                if k in params:
                    raise InputError(f'invalid fit spec key fit.measured.{i}.set."{k}": it is a fitted parameter too, '
                                     "expected either a fitted parameter or a value set for this test")
                if isinstance(v, float) and not math.isfinite(v):
                    raise InputError(f'invalid fit spec key fit.measured.{i}.set."{k}": got {v!r}, expected a finite value')
        tests = len(section.measured)
        least = tests * (first_iteration(section, len(priors)) if section.method == "bayesian_filter" else 2 * len(priors) + 3)
        if section.budget < least:
            raise InputError(f"invalid fit spec key fit.budget: got {section.budget}, expected at least {least} simulations "
                             f"for {len(priors)} parameters and {tests} measured test(s) with method {section.method}")
        base_dir = Path(base_dir)
        measured = [read_measured(m, base_dir, i) for i, m in enumerate(section.measured)]
        return cls(section, priors, measured, base_dir, source, data)

    def point(self, values: dict[str, float], test: int) -> dict[str, Any]:
        """The overrides of one run: the test's ``set`` and the parameters' values."""
        return {**self.section.measured[test].set, **values}

    def to_dict(self) -> dict[str, Any]:
        return {"fit": self.section.model_dump(mode="json"), "parameters": {p.key: p.to_dict() for p in self.priors}}


def first_iteration(section: FitSection, d: int) -> int:
    """Points of an iteration of the filter: ``per_iteration``, or
    max(24, 8·d): fewer than GrainLearning's rule of thumb ⌈10·d·ln d⌉ from 4 parameters on, for more iterations in a budget."""
    if section.per_iteration is not None:
        return section.per_iteration
    return max(MIN_PER_ITERATION, 8 * d)


class Fit:
    """An inverse calibration: ``Fit.load(spec).run(out)``.

    ``evaluator``: what runs the points (default: the base scenario's runs
    on the campaign runner, :class:`grainlink.fit_runs.ScenarioEvaluator`);
    any object with ``check(point)``, ``open(root)``, ``evaluate(points) ->
    list[RunResult]`` and ``close()`` will do
    (:class:`grainlink.fit_runs.FunctionEvaluator` wraps a Python model)."""

    def __init__(self, spec: FitSpec, evaluator: Evaluator | None = None) -> None:
        self.spec = spec
        self.evaluator = evaluator

    @classmethod
    def load(cls, path: str | Path, evaluator: Evaluator | None = None) -> "Fit":
        return cls(FitSpec.load(path), evaluator)

    @classmethod
    def from_dict(cls, data: dict[str, Any], base_dir: str | Path = ".", evaluator: Evaluator | None = None) -> "Fit":
        return cls(FitSpec.from_dict(data, base_dir), evaluator)

    def prepare(self, scheduler: str | None = None, workers: int | None = None,
                log: Callable[[str], None] = lambda m: None) -> Evaluator:
        """The evaluator, the spec checked against it (every bound of every
        parameter on every test, before any run)."""
        from grainlink.fit_runs import check_spec, default_evaluator

        if self.evaluator is None:
            self.evaluator = default_evaluator(self.spec, scheduler, workers, log)
        check_spec(self.spec, self.evaluator)
        return self.evaluator

    def run(self, out: str | Path | None = None, overwrite: bool = False, scheduler: str | None = None,
            workers: int | None = None, progress: Callable[[Any], None] | None = None, client: Client | None = None,
            log: Callable[[str], None] = lambda m: None) -> FitResult:
        """Runs the fit into ``out`` (None: nothing written, the result
        returned) and returns its :class:`grainlink.fit_methods.FitResult`.
        The runs are campaign runs (docs/campaigns.md): on ``client`` (a
        ``distributed.Client``), else the scheduler at ``scheduler``, else a
        LocalCluster of ``workers`` processes (default: one a core).
        A folder holding a fit of the same spec is continued: runs already
        done are not run again. Bad input (an unreachable scheduler too)
        raises InputError before anything is written."""
        from grainlink.fit_methods import run_method
        from grainlink.fit_outputs import fit_folder, mark, write_fit

        folder = fit_folder(self.spec, out, overwrite) if out is not None else None
        if client is not None and self.evaluator is None and (self.spec.base_path or self.spec.section.test) is not None:
            from grainlink.fit_runs import ScenarioEvaluator, base_of

            path, kw = base_of(self.spec)
            self.evaluator = ScenarioEvaluator(path, client=client, log=log, **kw)
        evaluator = self.prepare(scheduler, workers, log)
        try:
            if scheduler is not None and hasattr(evaluator, "connect"):
                evaluator.connect()  # an unreachable scheduler: refused, nothing written
            root = folder.open() if folder is not None else None
            try:
                if root is not None:
                    mark(root, self.spec)
                evaluator.open(root)
                result = run_method(self.spec, evaluator, progress=progress)
                if root is not None:
                    write_fit(self.spec, result, root, evaluator)
            except BaseException:
                if folder is not None:
                    folder.discard()
                raise
        finally:
            evaluator.close()
        if folder is not None:
            folder.commit()
        return result
