"""Campaign files: a base scenario, keys to vary ([grid], [design]) and
seeds, read and checked before anything runs (docs/campaigns.md).

Every key of [grid] and [design] is a dotted key of the resolved base
scenario (``grainlink check`` prints them; an element of an array of tables
by its index, ``platens.1.velocity``). Each run's scenario is the base file's
TOML with the run's values set in it, validated by the same loader as
``grainlink check`` (:meth:`grainlink.scenario.Scenario.from_dict`): a value
of the wrong type, or a design point that makes an invalid scenario, is
refused with the scenario's own message, naming the key and the point. A
run's id is a digest of its resolved scenario, so the same run always has
the same id (:func:`run_id`, a fit's runs too)."""

from __future__ import annotations

import copy
import difflib
import itertools
import json
import math
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TypeGuard

from grainlink._core import InputError
from grainlink.inputs import read_text, read_toml

if TYPE_CHECKING:
    from grainlink.scenario import Scenario

#: Keys of [campaign].
CAMPAIGN_KEYS = ("name", "base", "replicates", "seeds", "test", "sample", "material")
#: Keys of [design] that are not scenario keys.
DESIGN_KEYS = ("method", "count", "seed")
DESIGN_METHODS = ("sobol", "lhs", "halton", "random")
#: Scenario keys left out of a run's id: they change neither the physics nor
#: what is written (results are bitwise the same on any number of threads).
ID_FREE = (("time", "threads"), ("scenario", "name"))
#: The most runs a campaign file may describe.
MAX_RUNS = 1_000_000


@dataclass
class PlannedRun:
    """One run: its id, the values of the varied keys, its seed, and the
    scenario's TOML dict (the base file's, with the values set)."""

    run_id: str
    values: dict[str, Any]
    seed: int
    raw: dict[str, Any] | None = field(repr=False)


def _refuse(why: str) -> NoReturn:
    raise InputError(f"invalid campaign {why}")


def _shown(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, float) else repr(v)


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """[grid] and [design] keys, quoted (``"sample.defect" = …``) or bare
    (``sample.defect = …``, a nested table in TOML), as dotted strings."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, f"{key}."))
        else:
            out[key] = v
    return out


def resolve_key(resolved: dict[str, Any], key: str, where: str) -> Any:
    """The value of the dotted ``key`` in the resolved scenario; InputError
    naming it (and what its parent holds) if there is no such key."""
    node: Any = resolved
    done: list[str] = []
    for part in key.split("."):
        parent = ".".join(done) or "the scenario"
        if isinstance(node, dict):
            if part not in node:
                near = difflib.get_close_matches(part, list(node), n=1)
                hint = f"; did you mean {'.'.join([*done, near[0]])}?" if near else ""
                _refuse(f"key {where}.{json.dumps(key)}: the scenario has no key {key} ({parent} holds "
                        f"{', '.join(node)}){hint}")
            node = node[part]
        elif isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                _refuse(f"key {where}.{json.dumps(key)}: {parent} is an array of {len(node)}, expected an index "
                        f"0 to {len(node) - 1} after it, got {part!r}")
            node = node[int(part)]
        else:
            _refuse(f"key {where}.{json.dumps(key)}: {parent} is a value ({_shown(node)}), it has no key {part!r}")
        done.append(part)
    return node


def set_key(raw: dict[str, Any], resolved: dict[str, Any], key: str, value: Any) -> None:
    """Sets the dotted ``key`` to ``value`` in the scenario's TOML dict
    ``raw``; a table or array the file leaves to its default is first copied
    from the resolved scenario (the same values, so the same scenario)."""
    parts = key.split(".")
    node, res = raw, resolved
    for part in parts[:-1]:
        k: Any = int(part) if isinstance(node, list) else part
        res = res[k]
        child = node[k] if (isinstance(node, list) or k in node) else None
        if child is None:
            child = copy.deepcopy(res)
            node[k] = child
        node = child
    last = parts[-1]
    node[int(last) if isinstance(node, list) else last] = value


def load_base(path: Path, what: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The base scenario file of a campaign or a fit: its TOML dict and its
    resolved scenario; InputError "invalid {what}: …" if it is not a valid
    scenario."""
    from grainlink.scenario import Scenario

    try:
        raw = tomllib.loads(read_text(path, what))
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"invalid {what}: {path} is not TOML ({e})") from None
    try:
        resolved = Scenario.from_dict(copy.deepcopy(raw), path.parent, str(path)).resolved()
    except InputError as e:
        raise InputError(f"invalid {what}: {path}: {e}") from None
    return raw, resolved


def material_base_of(table: dict[str, Any], path: Path, where: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """The base of a campaign or a fit given as a material test (``test``,
    ``sample``, ``material`` in ``table``, paths relative to ``path``'s
    folder, never with ``base``): its scenario's TOML dict and its resolved
    scenario (material_scenario.material_base)."""
    from grainlink.material_scenario import material_base
    from grainlink.scenario import Scenario

    if "base" in table:
        raise InputError(f"invalid {where} key {where}.base: given with {where}.test, expected one of the two (a scenario "
                         "file, or a material test)")
    if "sample" not in table:
        raise InputError(f"invalid {where} key {where}.sample: missing, expected the sample of the {where}'s test (a "
                         "SAMPLE.toml or a folder written by grainlink sample)")
    raw = material_base(table["test"], table["sample"], table.get("material"), path.parent, where)
    try:
        resolved = Scenario.from_dict(copy.deepcopy(raw), path.parent, str(path)).resolved()
    except InputError as e:
        raise InputError(f"invalid {where} key {where}.test: the test's scenario is invalid: {e}") from None
    return raw, resolved


def scenario_with(base_raw: dict[str, Any], resolved: dict[str, Any], values: dict[str, Any], base: Path, seed: int | None = None) -> tuple[dict[str, Any], Scenario]:
    """The scenario of one run, as (its TOML dict, the validated Scenario):
    the base file's TOML dict ``base_raw`` (left unchanged) with each dotted
    key of ``values`` set (:func:`set_key`; ``resolved`` is the base's
    resolved scenario) and ``scenario.seed`` if ``seed`` is given, validated
    by the loader of ``grainlink check`` (InputError with the scenario's own
    message otherwise). Campaigns and fits build every run with it."""
    from grainlink.scenario import Scenario

    raw = copy.deepcopy(base_raw)
    for key, v in values.items():
        set_key(raw, resolved, key, copy.deepcopy(v))
    if seed is not None:
        set_key(raw, resolved, "scenario.seed", seed)
    return raw, Scenario.from_dict(copy.deepcopy(raw), Path(base).parent, str(base))


def run_id(resolved: dict[str, Any]) -> str:
    """16 hex digits of the sha256 of the resolved scenario's canonical JSON,
    without the keys in ID_FREE."""
    from grainlink.io import finite_json
    from grainlink.runner import _sha256

    d = copy.deepcopy(resolved)
    for section, key in ID_FREE:
        d.get(section, {}).pop(key, None)
    return _sha256(finite_json(d))[:16]


def _int(v: Any) -> TypeGuard[int]:
    return isinstance(v, int) and not isinstance(v, bool)


def _number(v: Any) -> bool:
    return (_int(v) or isinstance(v, float)) and math.isfinite(v)


class CampaignSpec:
    """A campaign file read and checked: ``CampaignSpec.load(path)``."""

    def __init__(self, data: dict[str, Any], path: Path) -> None:
        self.path = path
        self.warnings: list[str] = []
        unknown = [k for k in data if k not in ("campaign", "grid", "design")]
        if unknown:
            _refuse(f"table [{unknown[0]}]: unknown, expected [campaign], [grid] and [design]")
        c = self._table(data, "campaign")
        for k in c:
            if k not in CAMPAIGN_KEYS:
                near = difflib.get_close_matches(k, CAMPAIGN_KEYS, n=1)
                _refuse(f"key campaign.{k}: unknown key{f'; did you mean {near[0]!r}?' if near else ''} "
                        f"(expected one of {', '.join(CAMPAIGN_KEYS)})")
        self.name = c.get("name", path.stem)
        if not isinstance(self.name, str):
            _refuse(f"key campaign.name: got {_shown(self.name)}, expected a string")
        if "test" in c:  # a material test: test, sample, material (material_scenario.material_base)
            self.base, self.base_text = path.resolve(), f"test {c['test']} on {c.get('sample')}"
            self.base_raw, self.resolved = material_base_of(c, path, "campaign")
        elif "sample" in c or "material" in c:
            _refuse(f"key campaign.{'sample' if 'sample' in c else 'material'}: given without campaign.test, expected "
                    "campaign.test (a material test: ucs, tension, brazilian, biaxial) with it, or campaign.base alone")
        else:
            if "base" not in c:
                _refuse("key campaign.base: missing, expected the path of a scenario file (relative to the campaign file), "
                        "or campaign.test and campaign.sample (a material test)")
            if not isinstance(c["base"], str):
                _refuse(f"key campaign.base: got {_shown(c['base'])}, expected the path of a scenario file")
            self.base = (path.parent / c["base"]).resolve() if not Path(c["base"]).is_absolute() else Path(c["base"])
            self.base_text = c["base"]
            self.base_raw, self.resolved = load_base(self.base, "campaign key campaign.base")
        self.seeds = self._seeds(c)
        self.grid = self._grid(self._table(data, "grid"))
        self.design = self._design(self._table(data, "design"))
        self.keys = list(self.grid) + [k for k in self.design.get("ranges", {}) if k not in self.grid]
        if self.seeds is not None and "scenario.seed" in self.keys:
            _refuse("key scenario.seed: varied in [grid] or [design] and set by campaign.replicates or campaign.seeds, "
                    "expected one of the two")
        self.runs = self._plan()

    @classmethod
    def load(cls, path: str | Path) -> "CampaignSpec":
        path = Path(path)
        data = read_toml(path, "campaign")
        return cls(data, path)

    @staticmethod
    def _table(data: dict[str, Any], name: str) -> dict[str, Any]:
        t: dict[str, Any] = data.get(name, {})
        if not isinstance(t, dict):
            _refuse(f"key {name}: got {_shown(t)}, expected a table [{name}]")
        return t

    def _seeds(self, c: dict[str, Any]) -> list[int] | None:
        if "replicates" in c and "seeds" in c:
            _refuse("key campaign.seeds: given with campaign.replicates, expected one of the two")
        if "replicates" in c:
            r = c["replicates"]
            if not _int(r) or not 1 <= r <= MAX_RUNS:
                _refuse(f"key campaign.replicates: got {_shown(r)}, expected an integer from 1 to {MAX_RUNS}")
            return list(range(r))
        if "seeds" in c:
            s = c["seeds"]
            if not isinstance(s, list) or not s or not all(_int(x) and 0 <= x <= 2**63 - 1 for x in s):
                _refuse(f"key campaign.seeds: got {_shown(s)}, expected a non-empty array of integers ≥ 0")
            if len(set(s)) != len(s):
                _refuse(f"key campaign.seeds: got {_shown(s)}, expected each seed once")
            return list(s)
        return None

    def _grid(self, table: dict[str, Any]) -> dict[str, list[Any]]:
        grid = _flatten(table)
        for key, values in grid.items():
            resolve_key(self.resolved, key, "grid")
            if not isinstance(values, list) or not values:
                _refuse(f"key grid.{json.dumps(key)}: got {_shown(values)}, expected a non-empty array of the values to run")
            seen = set()
            for v in values:
                text = json.dumps(v, sort_keys=True)
                if text in seen:
                    _refuse(f"key grid.{json.dumps(key)}: the value {text} is given twice, expected each value once")
                seen.add(text)
        return grid

    def _design(self, table: dict[str, Any]) -> dict[str, Any]:
        if not table:
            return {}
        method = table.get("method", "sobol")
        if method not in DESIGN_METHODS:
            _refuse(f"key design.method: got {_shown(method)}, expected one of {', '.join(DESIGN_METHODS)}")
        count = table.get("count")
        if not _int(count) or not 1 <= count <= MAX_RUNS:
            _refuse(f"key design.count: got {_shown(count)}, expected the number of points, an integer from 1 to {MAX_RUNS}")
        seed = table.get("seed", 0)
        if not _int(seed) or seed < 0:
            _refuse(f"key design.seed: got {_shown(seed)}, expected an integer ≥ 0 (the design's own random seed)")
        ranges = _flatten({k: v for k, v in table.items() if k not in DESIGN_KEYS})
        if not ranges:
            _refuse("table [design]: no key to vary, expected at least one \"section.key\" = [low, high]")
        for key, r in ranges.items():
            if key in self.grid:
                _refuse(f"key design.{json.dumps(key)}: also in [grid], expected each key in one of them")
            resolve_key(self.resolved, key, "design")
            if not (isinstance(r, list) and len(r) == 2 and all(_number(x) for x in r) and r[0] < r[1]):
                _refuse(f"key design.{json.dumps(key)}: got {_shown(r)}, expected [low, high], two finite numbers with low < high")
        return {"method": method, "count": count, "seed": seed, "ranges": ranges,
                "points": self._points(method, count, seed, ranges)}

    def _points(self, method: str, count: int, seed: int, ranges: dict[str, list[Any]]) -> list[dict[str, Any]]:
        """The design's points: unit-cube samples of scipy.stats.qmc scaled to
        the ranges; a range of two integers gives integers (each equally
        likely)."""
        import numpy as np
        from scipy.stats import qmc

        d = len(ranges)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if method == "sobol":
                u = qmc.Sobol(d, scramble=True, rng=seed).random(count)
            elif method == "halton":
                u = qmc.Halton(d, scramble=True, rng=seed).random(count)
            elif method == "lhs":
                u = qmc.LatinHypercube(d, rng=seed).random(count)
            else:
                u = np.random.default_rng(seed).random((count, d))
        self.warnings += [f"[design]: {w.message}" for w in caught]
        points = []
        for row in u:
            p: dict[str, float] = {}
            for x, (key, (lo, hi)) in zip(row, ranges.items()):
                if _int(lo) and _int(hi):
                    p[key] = int(min(hi, lo + math.floor(float(x) * (hi - lo + 1))))
                else:
                    p[key] = float(lo + float(x) * (hi - lo))
            points.append(p)
        return points

    def _plan(self) -> list[PlannedRun]:
        grid_points = [dict(zip(self.grid, combo)) for combo in itertools.product(*self.grid.values())]
        design_points = self.design.get("points", [{}])
        seeds = self.seeds if self.seeds is not None else [None]
        total = len(grid_points) * len(design_points) * len(seeds)
        if total > MAX_RUNS:
            _refuse(f"file {self.path}: {total} runs, expected at most {MAX_RUNS}")
        runs: list[PlannedRun] = []
        ids: dict[str, dict[str, Any]] = {}
        for gp, (k, dp), seed in itertools.product(grid_points, enumerate(design_points), seeds):
            values = {**gp, **dp}
            try:
                raw, sc = scenario_with(self.base_raw, self.resolved, values, self.base, seed)
            except InputError as e:
                shown = ", ".join(f"{key} = {_shown(v)}" for key, v in values.items())
                if dp:
                    _refuse(f"[design]: point {k + 1} of {len(design_points)} ({shown}) gives an invalid scenario: {e}")
                _refuse(f"[grid]: the run {shown}{'' if seed is None else f', seed {seed}'} gives an invalid scenario: {e}")
            resolved = sc.resolved()
            del sc
            rid = run_id(resolved)
            if rid in ids:
                _refuse(f"[grid]: the runs {ids[rid]} and {values} are the same scenario (run {rid}), expected distinct runs")
            ids[rid] = values
            runs.append(PlannedRun(rid, values, int(resolved["scenario"]["seed"]), raw))
        return runs

    def resolved_spec(self) -> dict[str, Any]:
        """What campaign.json records of the file: the spec with its defaults
        and the design's points."""
        return {"name": self.name, "file": str(self.path), "base": self.base_text, "base_file": str(self.base),
                "seeds": self.seeds, "keys": self.keys, "grid": self.grid, "design": self.design}
