"""A material test's inputs from files (grainlink.material_tests): the sample
of ``--sample`` (a TOML file with a ``[sample]`` table or a folder written by
``grainlink sample``) and the ``[test]`` table of a scenario file. SI units."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from grainlink._core import InputError
from grainlink.material_settings import TestResult, TestSettings
from grainlink.materials import BondMaterial
from grainlink.sample import Sample

if TYPE_CHECKING:
    from grainlink.outdir import OutputFolder
    from grainlink.scenario import Scenario, TestSection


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
#: The sections a scenario with a [test] table may not set: the test makes its
#: own platens, loading, stops and outputs; why, and what sets it instead.
NOT_IN_A_TEST = {
    "platens": "the test places its own platens", "driven": "the test drives its own grains",
    "loading": "the test has no gravity", "friction": "the test's frictions are test.grain_friction and "
    "test.platen_friction", "damping": "the test's damping is test.local_damping", "stop": "the test stops by "
    "test.post_peak_fraction and test.max_strain", "output": "the test writes its own outputs",
    "speed": "the test runs with the engine's defaults",
}
#: Keys of [test] for one test only.
ONLY_FOR = {"confining": "biaxial", "servo_gain_fraction": "biaxial", "band": "tension"}


def _refuse(key: str, why: str) -> NoReturn:
    raise InputError(f"invalid scenario key {key}: {why}")


def _test_of(scenario: Scenario) -> TestSection:
    """The scenario's [test] table: these functions are called only for a scenario that has one."""
    t = scenario.model.test
    assert t is not None
    return t


def refuse_sections(scenario: Scenario) -> None:
    """A [test] scenario's sections that the test sets itself, refused
    naming the key (before anything else is checked against them)."""
    m = scenario.model
    for section, why in NOT_IN_A_TEST.items():
        if section in m.model_fields_set:
            _refuse(section, f"a scenario with a [test] table cannot set it ({why})")
    extra = sorted(m.time.model_fields_set - {"threads"})
    if extra:
        _refuse(f"time.{extra[0]}", "a scenario with a [test] table cannot set it (the test's time step is the "
                                    "engine's rule; time.threads only)")
    if len(m.materials) > 1:
        _refuse("materials.1", "a scenario with a [test] table has one material, the grains' (the platens are steel)")
    t = _test_of(scenario)
    for key, kind in ONLY_FOR.items():
        if key in t.model_fields_set and t.kind != kind:
            _refuse(f"test.{key}", f"got {getattr(t, key)!r}, but only the {kind} test takes it (test.kind = {t.kind!r})")
    if t.kind == "biaxial" and len(set(t.confining)) != len(t.confining):
        _refuse("test.confining", f"got {t.confining}, expected each lateral stress once")


def scenario_material(scenario: Scenario) -> BondMaterial:
    """The material of a [test] scenario: its bond law, criterion, contact
    law (the tests' default, elastic–frictional, unless [contact_law] is
    given), the density of its one material and sample.length."""
    m = scenario.model
    return BondMaterial(bond_law=scenario.bond_law, criterion=scenario.criterion, contact_law=scenario.contact_law,
                        density=m.materials[0].density, length=m.sample.length)


def scenario_settings(scenario: Scenario, threads: int | None = None) -> TestSettings:
    """The TestSettings of a [test] scenario: its [test] keys by their names;
    the engine's threads from ``threads`` or time.threads (0: one per core)."""
    from grainlink.material_settings import BOUNDS

    t = _test_of(scenario)
    n = threads or scenario.model.time.threads
    if n == 0:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return TestSettings(**{k: getattr(t, k) for k in BOUNDS}, movie=t.movie, threads=n)


def check_test_scenario(scenario: Scenario) -> None:
    """What the test would refuse (material_run.check_inputs), named by the
    scenario's keys; the engine built once on the sample (it checks the laws)."""
    from grainlink.material_drive import _simulation
    from grainlink.material_run import check_inputs

    t = _test_of(scenario)
    material, settings = scenario_material(scenario), scenario_settings(scenario, threads=1)
    try:
        _, _, geometry = check_inputs(t.kind, scenario.sample, material, settings, material.length)
    except InputError as e:
        text = str(e)
        if text.startswith("invalid band:"):
            raise InputError("invalid scenario key test.band:" + text.removeprefix("invalid band:")) from None
        raise
    _simulation(scenario.sample, material, settings, geometry)


def run_test(scenario: Scenario, threads: int | None = None) -> TestResult:
    """Runs the test of a [test] scenario and returns its result."""
    from grainlink.material_tests import biaxial, brazilian, tension, ucs

    t = _test_of(scenario)
    run = {"ucs": ucs, "tension": tension, "brazilian": brazilian, "biaxial": biaxial}[t.kind]
    kw = {"confining": t.confining} if t.kind == "biaxial" else {}
    material = scenario_material(scenario)
    return run(scenario.sample, material, scenario_settings(scenario, threads), length=material.length,
               check_rate=t.check_rate, **kw)


def _manifest(scenario: Scenario, result: TestResult | None, status: str, error: str | None, threads: int, wall: float) -> dict[str, Any]:
    import grainlink
    from grainlink.io import finite_json
    from grainlink.runner import _sha256

    s = result.summary if result is not None else {}
    parts = [] if result is None else (result.confinements or [result])
    resolved = scenario.resolved()
    return {"grainlink_version": grainlink.__version__, "status": status, "test": _test_of(scenario).kind,
            "stopped_by": s.get("stopped_by"), "error": error, "scenario_file": scenario.source, "scenario": resolved,
            "scenario_digest": _sha256(finite_json(resolved)), "seed": scenario.model.scenario.seed, "threads": threads,
            "steps": sum(int(r.summary["steps"]) for r in parts), "wall_time_s": wall}


def run_test_scenario(scenario: Scenario, out: str | Path, overwrite: bool = False,
                      threads: int | None = None) -> tuple[TestResult, dict[str, Path], OutputFolder]:
    """Runs a [test] scenario into ``out`` (the rules of every --out,
    grainlink.outdir): what ``grainlink test`` writes (material_outputs), and
    manifest.json (status ``finished`` or ``diverged``, the resolved scenario
    and its digest, seed, threads, steps, wall time). Returns (the result,
    the files written by name, the output folder). A divergence writes the
    curve up to it (status ``diverged``) and raises SimulationError."""
    import time

    from grainlink._core import SimulationError
    from grainlink.io import write_json
    from grainlink.material_outputs import write_test
    from grainlink.outdir import output_folder

    folder = output_folder(Path(out), overwrite, inputs=[scenario.source] if scenario.source else [])
    settings = scenario_settings(scenario, threads)
    kind = _test_of(scenario).kind
    title = f"{kind}, {len(scenario.sample)} grains"
    started = time.perf_counter()
    try:
        result = run_test(scenario, threads)
    except SimulationError as e:
        partial = getattr(e, "result", None)
        if partial is not None:
            with folder.writing() as d:
                write_test(partial, d, f"{kind}, diverged")
                write_json(d / "manifest.json", _manifest(scenario, partial, "diverged", str(e), settings.threads,
                                                          time.perf_counter() - started))
        raise
    with folder.writing() as d:
        files = write_test(result, d, title, movie=_test_of(scenario).movie)
        files["manifest"] = write_json(d / "manifest.json", _manifest(scenario, result, "finished", None, settings.threads,
                                                                      time.perf_counter() - started))
    return result, {k: folder.shown / Path(p).relative_to(d) for k, p in files.items()}, folder


def run_section(table: dict[str, Any], sample: Sample, material: BondMaterial | None = None, length: float | None = None) -> TestResult:
    """Runs the test of a ``[test]`` table (the scenario's schema, errors
    naming ``test.KEY``) on ``sample`` with ``material`` (the Python API's
    form of a [test] scenario)."""
    from grainlink.material_settings import BOUNDS
    from grainlink.material_tests import biaxial, brazilian, tension, ucs
    from grainlink.scenario import ScenarioModel, _explain

    from pydantic import ValidationError

    try:
        t = ScenarioModel.model_validate({"test": table}).test
    except ValidationError as e:
        raise InputError(_explain(e)) from None
    assert t is not None  # a [test] table was validated
    settings = TestSettings(**{k: getattr(t, k) for k in BOUNDS}, movie=t.movie)
    run = {"ucs": ucs, "tension": tension, "brazilian": brazilian, "biaxial": biaxial}[t.kind]
    kw = {"confining": t.confining} if t.kind == "biaxial" else {}
    return run(sample, material, settings, length=length, check_rate=t.check_rate, **kw)


# -- a material test as the base of a campaign or a fit ---------------------------------
#: [sample] keys that hold a path, relative to the file that holds them.
_PATH_KEYS = ("grains", "bonds", "table")


def _rebased(table: dict[str, Any], source_dir: Path, target_dir: Path) -> dict[str, Any]:
    """A [sample] table read from a file in ``source_dir`` with its relative
    paths made relative to ``target_dir`` instead (the same files)."""
    out = dict(table)
    for k in _PATH_KEYS:
        v = out.get(k)
        if isinstance(v, str) and v not in ("contacts", "none") and not Path(v).is_absolute():
            out[k] = os.path.relpath(source_dir / v, target_dir)
    return out


def material_base(kind: Any, sample: Any, material: Any, folder: Path, where: str) -> dict[str, Any]:
    """The scenario (a TOML dict, paths relative to ``folder``) of a material
    test given as ``test = KIND, sample = S, material = M`` in a campaign or a
    fit (``where``: "campaign", "fit"): S a SAMPLE.toml (its [sample],
    [scenario] and [dispersion]) or a folder written by ``grainlink sample``,
    M a material file (default: the paper's material, as ``grainlink test``).
    The same test as ``grainlink test KIND --sample S --material M``."""
    from grainlink.genesis import folder_keys
    from grainlink.inputs import read_toml

    if not isinstance(kind, str):
        raise InputError(f"invalid {where} key {where}.test: got {kind!r}, expected the name of a test (ucs, tension, "
                         "brazilian, biaxial)")
    if not isinstance(sample, str):
        raise InputError(f"invalid {where} key {where}.sample: got {sample!r}, expected the path of a SAMPLE.toml or of "
                         "a folder written by grainlink sample (relative to this file)")
    raw: dict[str, Any] = {"test": {"kind": kind}}
    path = folder / sample
    if path.is_dir():
        _, keys = folder_keys(path, f"{where} key {where}.sample")
        raw["sample"] = {"generator": "file", "grains": sample}
        has_length = "length" in keys
    elif path.is_file():
        data = read_toml(path, f"{where} key {where}.sample")
        if not isinstance(data.get("sample"), dict):
            raise InputError(f"invalid {where} key {where}.sample: {path} holds no [sample] table, expected one with the "
                             "keys of a scenario's (docs/scenario.md)")
        raw["sample"] = _rebased(data["sample"], path.parent, folder)
        raw.update({k: data[k] for k in ("scenario", "dispersion") if k in data})
        has_length = "length" in data["sample"]
    else:
        raise InputError(f"invalid {where} key {where}.sample: {path} does not exist, expected a SAMPLE.toml or a folder "
                         "written by grainlink sample")
    if material is not None:
        if not isinstance(material, str):
            raise InputError(f"invalid {where} key {where}.material: got {material!r}, expected the path of a material file")
        try:
            m = BondMaterial.load(folder / material)
        except InputError as e:
            raise InputError(f"invalid {where} key {where}.material: {e}") from None
        raw["bond_law"], raw["criterion"] = m.bond_law.to_dict(), m.criterion.to_dict()
        if m.contact_law is not None:
            raw["contact_law"] = m.contact_law.to_dict()
        raw["materials"] = [{"name": "grains", "density": m.density}]
        if not has_length:
            raw["sample"]["length"] = m.length
    return raw
