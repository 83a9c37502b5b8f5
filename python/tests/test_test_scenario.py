"""A scenario file's [test] table (docs/scenario.md, `test`): `grainlink run`
of it writes what `grainlink test` writes, bit for bit, and `grainlink
check` refuses what the test would refuse, naming the dotted key."""

import json
import re

import pytest
from typer.testing import CliRunner

from grainlink import samples
from grainlink.cli import app
from grainlink.io import write_csv

RUNNER = CliRunner()
#: Summary keys that measure the machine, not the run.
TIMINGS = ("wall_time_s", "particle_steps_per_s")


def write_folder(sample, folder):
    """grains.csv and bonds.csv, as `grainlink sample` writes them (no sample.json)."""
    folder.mkdir()
    write_csv(folder / "grains.csv", ["id", "x_m", "y_m", "radius_m"],
              ((int(i), float(x), float(y), float(r)) for i, (x, y), r in zip(sample.ids, sample.positions, sample.radii)))
    write_csv(folder / "bonds.csv", ["id", "grain_i", "grain_j"], (tuple(int(v) for v in b) for b in sample.bonds))
    return folder


def untimed(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMINGS}


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("samples")
    return {"lattice": write_folder(samples.hexagonal_lattice(10, 8), root / "lattice"),
            "disc": write_folder(samples.hexagonal_lattice(17, 15, shape="disc"), root / "disc")}


@pytest.mark.parametrize("kind, sample, keys, flags", [
    ("ucs", "lattice", "platen_friction = 0.1\n", ["--platen-friction", "0.1"]),
    ("tension", "lattice", "", []),
    ("brazilian", "disc", "", []),
    ("biaxial", "lattice", "confining = [0.0, 5.0e5]\nmax_strain = 0.01\n", None),
])
def test_run_of_a_test_scenario_writes_what_grainlink_test_writes(kind, sample, keys, flags, folders, tmp_path):
    """The same sample (a folder read by generator 'file'), the same
    settings: curve.csv and events.csv byte for byte, summary.json equal but
    for the wall time; the run also writes manifest.json (finished). biaxial
    through the Python API (the command has no --max-strain): its
    confinements' folders compared the same way."""
    import grainlink as gl
    from grainlink.material_outputs import write_test
    from grainlink.material_tests import load_sample

    scenario = tmp_path / "test.toml"
    scenario.write_text(f'[sample]\ngenerator = "file"\ngrains = "{folders[sample]}"\n\n[test]\nkind = "{kind}"\n{keys}')
    checked = RUNNER.invoke(app, ["check", str(scenario)])
    assert checked.exit_code == 0, checked.output
    assert f"a {kind} test" in checked.output
    a, b = tmp_path / "run", tmp_path / "test"
    r = RUNNER.invoke(app, ["run", str(scenario), "--out", str(a)])
    assert r.exit_code == 0, r.output
    if flags is None:
        smp, _ = load_sample(folders[sample])
        result = gl.tests.biaxial(smp, settings=gl.tests.TestSettings(max_strain=0.01), confining=(0.0, 5e5))
        write_test(result, b, "biaxial")
        parts = ["confining_0Pa", "confining_500000Pa"]
    else:
        r = RUNNER.invoke(app, ["test", kind, "--sample", str(folders[sample]), "--out", str(b), *flags])
        assert r.exit_code == 0, r.output
        parts = ["."]
    for part in parts:
        for name in ("curve.csv", "events.csv"):
            assert (a / part / name).read_bytes() == (b / part / name).read_bytes(), f"{part}/{name}"
        sa, sb = (json.loads((d / part / "summary.json").read_text()) for d in (a, b))
        assert untimed(sa) == untimed(sb)
    assert untimed(json.loads((a / "summary.json").read_text())) == untimed(json.loads((b / "summary.json").read_text()))
    m = json.loads((a / "manifest.json").read_text())
    assert m["status"] == "finished" and m["test"] == kind and m["scenario"]["test"]["kind"] == kind
    assert "platens" not in m["scenario"] and "stop" not in m["scenario"]


BASE = '[sample]\ngenerator = "triangular_rows"\nrows = [10, 9, 10, 9]\n'


@pytest.mark.parametrize("text, pattern", [
    ('[test]\nkind = "biaxial"\nconfining = [1.0e6, -2.0]\n', r"test\.confining\.1: got -2\.0, expected a value ≥ 0"),
    ('[test]\nkind = "ucs"\nconfining = [1.0e6]\n', r"test\.confining: .*only the biaxial test"),
    ('[test]\nkind = "ucss"\n', r"test\.kind: got 'ucss'"),
    ('[test]\nkind = "ucs"\nstrain_rate = -1.0\n', r"test\.strain_rate: got -1\.0, expected a value > 0"),
    ('[test]\nkind = "ucs"\nplaten_friction = "0.1"\n', r"test\.platen_friction: got '0\.1'"),
    ('[test]\nkind = "tension"\nband = 1.0\n', r"test\.band: got 1 m, which leaves no free grain"),
    ('[test]\nkind = "brazilian"\n', r"the brazilian test needs a disc-shaped sample"),
    ('[test]\nkind = "ucs"\nspeed = 1.0\n', r"test\.speed: unknown key"),
    ('[friction]\ndefault = 0.2\n[test]\nkind = "ucs"\n', r"key friction: .*test\.grain_friction"),
    ('[stop]\nmax_steps = 10\n[test]\nkind = "ucs"\n', r"key stop: a scenario with a \[test\] table cannot set it"),
    ('[time]\ndt = 1e-7\n[test]\nkind = "ucs"\n', r"key time\.dt:"),
    ('[[platens]]\nside = "top"\n[test]\nkind = "ucs"\n', r"key platens:"),
])
def test_check_refuses_a_bad_test_scenario_naming_the_key(text, pattern, tmp_path):
    """Exit 2, the dotted key and what was expected; the same refusal from
    `run`, which writes nothing."""
    f = tmp_path / "bad.toml"
    f.write_text(BASE + text)
    for args in (["check", str(f)], ["run", str(f), "--out", str(tmp_path / "out")]):
        r = RUNNER.invoke(app, args)
        assert r.exit_code == 2, r.output
        assert re.search(pattern, r.output), r.output
    assert not (tmp_path / "out").exists()


def test_a_scenario_without_test_resolves_as_before():
    """No [test]: the resolved scenario has no test key, so the run ids and
    digests of every existing scenario stay what they were."""
    from grainlink.scenario import Scenario

    assert "test" not in Scenario.from_dict({"sample": {"generator": "triangular_rows", "rows": [3, 2]}}).resolved()
