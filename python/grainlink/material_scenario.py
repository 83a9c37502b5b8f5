"""A material test's inputs from files (grainlink.material_tests): the sample
of ``--sample`` (a TOML file with a ``[sample]`` table or a folder written by
``grainlink sample``) and the ``[test]`` table of a scenario file. SI units."""

from __future__ import annotations

from pathlib import Path

from grainlink._core import InputError
from grainlink.material_settings import TestResult, TestSettings
from grainlink.materials import BondMaterial
from grainlink.sample import Sample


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
def _test_section_model():
    """The pydantic model of a ``[test]`` table (built on first use: pydantic
    is not needed by the tests' Python API)."""
    from typing import Annotated, Literal, Optional

    from pydantic import BaseModel, ConfigDict, Field

    class TestSection(BaseModel):
        """The material test a scenario file runs on its ``[sample]``: the
        keys are the command's flags and TestSettings' fields (SI)."""

        __test__ = False
        model_config = ConfigDict(extra="forbid", validate_default=True, strict=True, allow_inf_nan=False)
        type: Literal["ucs", "tension", "brazilian", "biaxial"] = Field(description="The test.")
        confining: Annotated[list[Annotated[float, Field(ge=0)]], Field(min_length=1)] = Field(
            default_factory=lambda: [1e6, 2e6], description="biaxial: lateral stresses (Pa, compression positive).")
        strain_rate: Optional[Annotated[float, Field(gt=0)]] = Field(None, description="Axial strain rate (1/s); default the quasi-static rule.")
        platen_friction: float = Field(0.0, ge=0, description="μ between grains and platens.")
        grain_friction: float = Field(0.3, ge=0, description="μ between grains.")
        local_damping: float = Field(0.7, ge=0, lt=1, description="Local damping α.")
        post_peak_fraction: float = Field(0.8, gt=0, lt=1, description="Stop below this fraction of the peak after a rupture.")
        max_strain: float = Field(0.05, gt=0, lt=1, description="Stop at this axial strain.")
        band: Optional[Annotated[float, Field(gt=0)]] = Field(None, description="tension: end band thickness (m); default 2 largest radii.")
        check_rate: bool = Field(False, description="Run again at half the rate and report the change of the strength.")
        movie: bool = Field(False, description="Keep snapshots for a movie.")

    return TestSection


def parse_test_table(table: dict):
    """A validated ``[test]`` table; errors name the dotted key (``test.strain_rate``),
    the value and what was expected."""
    from pydantic import ValidationError

    if not isinstance(table, dict):
        raise InputError(f"invalid scenario key test: got {table!r}, expected a table")
    try:
        return _test_section_model().model_validate(table)
    except ValidationError as e:
        err = e.errors()[0]
        key = ".".join(["test", *(str(p) for p in err["loc"])])
        if err["type"] == "extra_forbidden":
            names = ", ".join(_test_section_model().model_fields)
            raise InputError(f"invalid scenario key {key}: unknown key (expected one of {names})") from None
        shown = "nothing" if err["type"] == "missing" else repr(err.get("input"))
        expected = "a value (the key is required)" if err["type"] == "missing" else err["msg"].removeprefix("Input should be ")
        raise InputError(f"invalid scenario key {key}: got {shown}, expected {expected}") from None


def run_section(table: dict, sample: Sample, material: BondMaterial | None = None, length: float | None = None) -> TestResult:
    """Runs the test of a ``[test]`` table (see :func:`parse_test_table`) on ``sample``."""
    t = parse_test_table(table)
    settings = TestSettings(strain_rate=t.strain_rate, platen_friction=t.platen_friction, grain_friction=t.grain_friction,
                            local_damping=t.local_damping, post_peak_fraction=t.post_peak_fraction, max_strain=t.max_strain,
                            band=t.band, movie=t.movie)
    from grainlink.material_tests import biaxial, brazilian, tension, ucs

    run = {"ucs": ucs, "tension": tension, "brazilian": brazilian, "biaxial": biaxial}[t.type]
    kw = {"confining": t.confining} if t.type == "biaxial" else {}
    return run(sample, material, settings, length=length, check_rate=t.check_rate, **kw)
