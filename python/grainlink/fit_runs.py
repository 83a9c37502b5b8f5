"""Evaluating the points of a fit: the narrow interface the methods call,

    evaluator.evaluate(points: list[dict[dotted key, value]]) -> list[RunResult]

with ``check(point)`` (refuse, before any run, a point that would make an
invalid input), ``columns(point)`` (the columns its curves will have),
``open(root)`` before the runs and ``close()`` after.

- :class:`ScenarioEvaluator`: a fit is a campaign. Each point is a run of the
  base scenario with the point's keys set in its TOML table before
  validation (:func:`grainlink.campaign_spec.scenario_with`, the campaign's
  own, so a point is refused by the very checks of ``grainlink run``); its
  id is the campaign's (:func:`grainlink.campaign_spec.run_id`). A batch of
  points is submitted at once to the campaign runner
  (:class:`grainlink.campaign.CampaignState` on a
  :class:`grainlink.campaign.Cluster`: a LocalCluster of ``workers``
  processes, started at the first batch that has a run to do, or a
  scheduler by address), which writes ``OUT/runs/<run_id>/`` (beside, then
  renamed), ``OUT/runs.parquet`` and ``OUT/runs.csv``
  (:mod:`grainlink.campaign_table`) and ``OUT/campaign.json``. A run already
  done is not run again: the same command continues a fit.
- :class:`FunctionEvaluator`: a Python model of the parameters returning its
  curves (tests, cheap surrogates), through the same interface and the same
  table."""

from __future__ import annotations

import copy
import hashlib
import json
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Protocol

import numpy as np

import grainlink
from grainlink._core import InputError
from grainlink.campaign_spec import PlannedRun, load_base, run_id, scenario_with
from grainlink.campaign_table import read_results, table_columns, write_table

if TYPE_CHECKING:
    from distributed import Client

    from grainlink.campaign import CampaignState, Cluster
    from grainlink.fit import FitSpec
    from grainlink.scenario import Scenario


@dataclass
class RunResult:
    """One evaluation: ``status`` ok | failed | diverged; ``curves`` the
    run's series (column name → array) when ok; ``error`` the message
    otherwise; ``run_id`` and ``folder`` where its outputs are."""

    status: str
    curves: dict[str, np.ndarray] | None = None
    error: str | None = None
    run_id: str = ""
    folder: Path | None = None
    wall_s: float = 0.0


class Evaluator(Protocol):
    """What runs a fit's points (:class:`grainlink.fit.Fit`'s ``evaluator``):
    :class:`ScenarioEvaluator`, :class:`FunctionEvaluator` or any object
    with these methods."""

    def check_key(self, key: str, numeric: bool) -> str | None: ...
    def check(self, point: dict[str, Any]) -> None: ...
    def columns(self, point: dict[str, Any]) -> list[str] | None: ...
    def open(self, root: Path | None) -> None: ...
    def evaluate(self, points: list[dict[str, Any]]) -> list[RunResult]: ...
    def close(self) -> None: ...


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _read_series(path: Path) -> dict[str, np.ndarray]:
    from grainlink.results import _read_table

    return {k: np.asarray(v, dtype=float) for k, v in _read_table(path).items()}


class FitCampaign:
    """The campaign of a fit, seen by :class:`grainlink.campaign.CampaignState`
    (it is its own ``spec``): the runs asked for so far (and, on a resumed
    fit, those campaign.json lists), the keys they set."""

    def __init__(self, base: Path) -> None:
        self.spec = self
        self.base = base
        self.name = f"fit of {base.name}"
        self._runs: dict[str, PlannedRun] = {}
        self.keys: list[str] = []

    @property
    def runs(self) -> list[PlannedRun]:
        return list(self._runs.values())

    def add(self, run: PlannedRun) -> None:
        self._runs[run.run_id] = run
        self.keys += [k for k in run.values if k not in self.keys]

    def resolved_spec(self) -> dict[str, Any]:
        """What campaign.json records: ``kind`` fit (``grainlink campaign``
        refuses the folder), the base, the keys; no grid, no design."""
        return {"kind": "fit", "name": self.name, "base": str(self.base), "base_file": str(self.base), "seeds": None,
                "keys": self.keys, "grid": {}, "design": {}}


class ScenarioEvaluator:
    """Points run as the base scenario with their keys set, as campaign runs
    (see the module). ``client``: a ``distributed.Client`` to run on; else
    ``scheduler`` (an address); else a LocalCluster of ``workers`` processes
    (default: one a core, as ``grainlink campaign``)."""

    def __init__(self, base: Path, *, client: Client | None = None, scheduler: str | None = None, workers: int | None = None,
                 log: Callable[[str], None] = lambda m: None,
                 base_scenario: tuple[dict[str, Any], dict[str, Any]] | None = None) -> None:
        from grainlink.runner import _flat

        if workers is not None and workers < 1:
            raise InputError(f"invalid --workers: got {workers}, expected a count ≥ 1")
        self.base = Path(base)
        # base_scenario: (TOML dict, resolved) of a base not read from ``base``
        # (a material test, fit.test; ``base`` is then the spec file).
        self.raw, self.resolved = base_scenario or load_base(self.base, "fit spec key fit.base")
        self.test = self.resolved.get("test")
        self.flat = _flat(self.resolved)
        self.client, self.scheduler, self.workers, self.log = client, scheduler, workers, log
        self.cluster: Cluster | None = None
        self.state: CampaignState | None = None
        self.scratch: Path | None = None

    # -- checks ---------------------------------------------------------------
    def check_key(self, key: str, numeric: bool) -> str | None:
        """Why ``key`` cannot be set (None if it can)."""
        if key not in self.flat:
            import difflib

            near = difflib.get_close_matches(key, list(self.flat), n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            return f"not a key of the resolved scenario {self.base}{hint} (grainlink check {self.base} prints them)"
        v = self.flat[key]
        if numeric and v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            return f"the scenario's value is {v!r}, not a number, so it cannot be fitted"
        return None

    def _values(self, point: dict[str, Any]) -> dict[str, Any]:
        """The point as the scenario's values: a fitted float on a key whose
        value is an integer is rounded to the nearest integer."""
        out = {}
        for key, value in point.items():
            old = self.flat.get(key)
            if isinstance(old, int) and not isinstance(old, bool) and isinstance(value, float):
                value = int(round(value))
            out[key] = value
        return out

    def planned(self, point: dict[str, Any]) -> tuple[PlannedRun, Scenario]:
        """The campaign run of ``point`` and its validated scenario
        (InputError naming the key otherwise)."""
        values = self._values(point)
        raw, sc = scenario_with(self.raw, self.resolved, values, self.base)
        resolved = sc.resolved()
        return PlannedRun(run_id(resolved), values, int(resolved["scenario"]["seed"]), raw), sc

    def scenario_for(self, point: dict[str, Any]) -> Scenario:
        """The validated scenario of ``point`` (InputError naming the key otherwise)."""
        return self.planned(point)[1]

    def check(self, point: dict[str, Any]) -> None:
        self.scenario_for(point)

    def columns(self, point: dict[str, Any]) -> list[str]:
        from grainlink.runner import series_columns

        sc = self.scenario_for(point)
        if sc.model.test is not None:  # a material test: its curve.csv (each confinement's for biaxial)
            from grainlink.material_outputs import curve_columns

            return curve_columns(sc.model.test.kind, sc.model.test.confining)
        return series_columns(len(sc.platen_list))

    # -- runs -----------------------------------------------------------------
    def connect(self) -> None:
        """The cluster: the client given, the scheduler's (InputError if it
        cannot be reached), or a LocalCluster started now."""
        if self.cluster is None:
            from grainlink.campaign import Cluster, cores

            workers = self.workers or cores()
            self.cluster = Cluster(self.client, self.scheduler, workers, self.log)

    def open(self, root: Path | None) -> None:
        """The fit's folder (None: a temporary one, removed by close()): the
        runs its campaign.json and runs.parquet hold are read back."""
        from grainlink.campaign import CampaignState

        if root is None:
            self.scratch = Path(tempfile.mkdtemp(prefix="grainlink-fit-"))
            root = self.scratch
        campaign = FitCampaign(self.base)
        try:
            old = json.loads((root / "campaign.json").read_text()) if (root / "campaign.json").is_file() else {"runs": []}
            for r in old["runs"]:
                campaign.add(PlannedRun(r["run_id"], r["values"], r["seed"], raw=None))
        except (OSError, ValueError, KeyError, TypeError) as e:
            raise InputError(f"invalid --out: {root / 'campaign.json'} is not a fit's campaign grainlink can go on "
                             f"with ({e!r})") from None
        self.state = CampaignState(root, campaign)
        self.state.load_rows()

    def evaluate(self, points: list[dict[str, Any]]) -> list[RunResult]:
        if self.state is None:
            self.open(None)
        assert self.state is not None and isinstance(self.state.campaign, FitCampaign)  # open() made them
        state, campaign = self.state, self.state.campaign
        planned: list[PlannedRun | InputError] = []
        for p in points:
            try:
                run = self.planned(p)[0]
            except InputError as e:
                planned.append(e)
                continue
            campaign.add(run)
            planned.append(run)
        batch = list({r.run_id: r for r in planned if isinstance(r, PlannedRun)}.values())
        todo = state.pending(batch, retry_failed=False)
        if todo:
            self.connect()
            assert self.cluster is not None  # connect() made it
            state.todo = todo
            state.write_campaign()
            state.execute(self.cluster, 1, False, self.log)
        elif batch:
            state.write_campaign()
            state.write_table()
        return [RunResult("failed", error=str(r)) if isinstance(r, InputError) else self._result(r.run_id)
                for r in planned]

    def _result(self, rid: str) -> RunResult:
        assert self.state is not None  # evaluate() opened it
        row = self.state.rows[rid]
        folder = self.state.runs_dir / rid
        status, error = row["status"], row.get("error")
        curves = None
        if status == "ok":
            try:
                if self.test is not None:
                    from grainlink.material_outputs import read_curves

                    curves = read_curves(folder)
                else:
                    curves = _read_series(folder / "series.csv")
            except (OSError, InputError, ValueError) as e:
                status, error = "failed", f"its series.csv cannot be read: {e}"
        return RunResult(status, curves, error, rid, None if self.scratch is not None else folder,
                         float(row.get("wall_s") or 0.0))

    def close(self) -> None:
        """Closes a LocalCluster this evaluator started and removes a
        temporary folder."""
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None
        if self.scratch is not None:
            shutil.rmtree(self.scratch, ignore_errors=True)
            self.scratch = None
            self.state = None


class FunctionEvaluator:
    """A Python model as the evaluator: ``model(point) -> {column: array}``.
    A model that raises gives a ``failed`` run, one returning a non-finite
    value a ``diverged`` one. ``keys``: the keys it accepts (None: any).
    Its runs go into the same runs.parquet / runs.csv as a campaign's (no
    summary, no folder)."""

    def __init__(self, model: Callable[[dict[str, Any]], dict[str, Any]], keys: list[str] | None = None) -> None:
        self.model = model
        self.keys = None if keys is None else set(keys)
        self.calls = 0
        self.root: Path | None = None
        self.rows: dict[str, dict[str, Any]] = {}
        self.columns_of_keys: list[str] = []

    def check_key(self, key: str, numeric: bool) -> str | None:
        if self.keys is not None and key not in self.keys:
            return f"not a key of the model (expected one of {', '.join(sorted(self.keys))})"
        return None

    def check(self, point: dict[str, Any]) -> None:
        return None

    def columns(self, point: dict[str, Any]) -> list[str] | None:
        return None

    def open(self, root: Path | None) -> None:
        self.root = root
        self.rows = {} if root is None else read_results(root)

    def close(self) -> None:
        return None

    def evaluate(self, points: list[dict[str, Any]]) -> list[RunResult]:
        out = []
        for p in points:
            rid = hashlib.sha256(_canonical(p).encode()).hexdigest()[:16]
            t0 = time.perf_counter()
            self.calls += 1
            try:
                curves = {k: np.asarray(v, dtype=float) for k, v in self.model(dict(p)).items()}
                bad = [k for k, v in curves.items() if not np.all(np.isfinite(v))]
                r = RunResult("diverged", None, f"non-finite {bad[0]}", rid) if bad else RunResult("ok", curves, None, rid)
            except Exception as e:  # a model's failure is recorded, the fit goes on
                r = RunResult("failed", None, f"{type(e).__name__}: {e}", rid)
            r.wall_s = time.perf_counter() - t0
            self.columns_of_keys += [k for k in p if k not in self.columns_of_keys]
            self.rows[rid] = {"run_id": rid, **copy.deepcopy(p), "seed": None, "status": r.status, "error": r.error,
                              "wall_s": r.wall_s, "worker": "local", "grainlink_version": grainlink.__version__}
            out.append(r)
        if self.root is not None:
            rows = list(self.rows.values())
            write_table(self.root, table_columns(self.columns_of_keys, rows), rows)
        return out


def default_evaluator(spec: FitSpec, scheduler: str | None = None, workers: int | None = None,
                      log: Callable[[str], None] = lambda m: None) -> ScenarioEvaluator:
    """The evaluator of ``spec``: its base scenario's runs on the campaign
    runner, on the scheduler at ``scheduler`` or a LocalCluster of
    ``workers`` processes (default: one a core)."""
    path, kw = base_of(spec)
    return ScenarioEvaluator(path, scheduler=scheduler, workers=workers, log=log, **kw)


def base_of(spec: FitSpec) -> tuple[Path, dict[str, Any]]:
    """The base of ``spec``'s runs, as ScenarioEvaluator takes it: the base
    scenario's path, or for a material test (fit.test, fit.sample,
    fit.material) the spec's path with ``base_scenario``."""
    from grainlink.campaign_spec import material_base_of

    sec = spec.section
    if sec.test is not None:
        path = Path(spec.source) if spec.source else spec.base_dir / "fit.toml"
        table = {k: getattr(sec, k) for k in ("test", "sample", "material", "base") if getattr(sec, k) is not None}
        return path, {"base_scenario": material_base_of(table, path, "fit")}
    if spec.base_path is None:
        raise InputError("invalid fit spec key fit.base: missing, expected the path of the base scenario, or fit.test "
                         "and fit.sample (a material test)")
    return spec.base_path, {}


def check_spec(spec: FitSpec, evaluator: Evaluator) -> None:
    """Every key of the spec settable, every test's scenario valid and holding
    its simulated columns, and every bound of every parameter valid on every
    test: refused (InputError naming the key) before any run."""
    for i, m in enumerate(spec.measured):
        for key in m.spec.set:
            why = evaluator.check_key(key, numeric=False)
            if why:
                raise InputError(f'invalid fit spec key fit.measured.{i}.set."{key}": {why}')
    for p in spec.priors:
        why = evaluator.check_key(p.key, numeric=True)
        if why:
            raise InputError(f'invalid fit spec key parameters."{p.key}": {why}')
    mid = {p.key: float(p.from_unit(0.5)) for p in spec.priors}
    for i, m in enumerate(spec.measured):
        try:
            evaluator.check(spec.point(mid, i))
            cols = evaluator.columns(spec.point(mid, i))
        except InputError as e:
            raise InputError(f"invalid fit spec key fit.measured.{i}.set: the test's scenario is invalid: {e}") from None
        for name in ("simulated_x", "simulated_y"):
            col = getattr(m.spec, name)
            if cols is not None and col not in cols:
                raise InputError(f"invalid fit spec key fit.measured.{i}.{name}: got {col!r}, expected a column of the "
                                 f"simulation's series.csv ({', '.join(cols)})")
        for p in spec.priors:
            for bound in (p.low, p.high):
                try:
                    evaluator.check(spec.point({**mid, p.key: bound}, i))
                except InputError as e:
                    raise InputError(f'invalid fit spec key parameters."{p.key}": the bound {bound!r} gives an invalid '
                                     f"scenario for test {i} ({m.name}): {e}") from None

