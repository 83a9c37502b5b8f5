"""Inverse calibration (grainlink fit, docs/calibration.md).

First on a cheap synthetic forward model through the same evaluator
interface as the simulator's: a smooth force–displacement law with a known
truth, its curve plus Gaussian noise as the measurement. The expected
values are the truth the measurement was made with; the tolerances are the
issue's (every identifiable parameter within 5%, the truth inside the 95%
interval, at most 200 simulations for 4 parameters). Then one fit of real
grainlink runs, and the refusals of bad specs (exit 2 naming the key)."""

from __future__ import annotations

import functools
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import grainlink as gl
from grainlink._core import InputError
from grainlink.cli import app
from grainlink.fit import Fit
from grainlink.fit_runs import FunctionEvaluator

#: The synthetic truth: initial stiffness k (N/m), strength f (N), displacement s (m) of the softening,
#: residual fraction r of the strength after it, and a key "z" the curve does not depend on.
TRUTH = {"k": 2.0e6, "f": 1500.0, "s": 1.6e-3, "r": 0.3, "z": 0.3}
PRIORS = {"k": [1.0e6, 4.0e6], "f": [800.0, 2500.0], "s": [1.0e-3, 2.4e-3], "r": [0.05, 0.8], "z": [0.0, 1.0]}
X = np.linspace(0.0, 2.5e-3, 60)


def synthetic_curve(p: dict) -> dict:
    """y = k x / (1 + (k x / f)³)^(1/3) × (r + (1 − r) / (1 + (x/s)⁶)):
    elastic at the start (slope k), rounding off to the strength f,
    softening around x = s to the residual r f."""
    k, f, s, r = (p.get(key, TRUTH[key]) for key in ("k", "f", "s", "r"))
    y = k * X / (1 + (k * X / f) ** 3) ** (1 / 3) * (r + (1 - r) / (1 + (X / s) ** 6))
    return {"displacement_m": X, "force_N": y}


def _measured(tmp_path, noise=0.02, seed=1):
    truth = synthetic_curve(TRUTH)
    rng = np.random.default_rng(seed)
    y = truth["force_N"] + noise * np.max(truth["force_N"]) * rng.standard_normal(len(X))
    path = tmp_path / "measured.csv"
    path.write_text("displacement_m,force_N\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(X, y)))
    return path


def _spec(keys, budget, method="bayesian_filter", noise=0.02):
    return {"fit": {"budget": budget, "method": method, "seed": 3,
                    "measured": [{"curve": "measured.csv", "x": "displacement_m", "y": "force_N", "noise": noise,
                                  "simulated_x": "displacement_m", "simulated_y": "force_N", "until": "all"}]},
            "parameters": {k: PRIORS[k] for k in keys}}


@functools.cache
def _fit_once(keys: tuple, budget: int, method: str):
    tmp = Path(tempfile.mkdtemp(prefix="grainlink-test-fit-"))
    _measured(tmp)
    ev = FunctionEvaluator(synthetic_curve, keys=list(PRIORS))
    result = Fit.from_dict(_spec(list(keys), budget, method), tmp, evaluator=ev).run()
    return result, ev


def _fit(tmp_path, keys, budget, method="bayesian_filter"):
    """The fit of the synthetic problem (the measured curve is the same for
    every test: seeded), run once per keys, budget and method."""
    _measured(tmp_path)
    return _fit_once(tuple(keys), budget, method)


@pytest.mark.parametrize("keys", [["k", "f"], ["k", "f", "s"], ["k", "f", "s", "r"]])
def test_the_filter_recovers_the_synthetic_truth(tmp_path, keys):
    result, ev = _fit(tmp_path, keys, 200)
    s = result.summary
    assert ev.calls <= 200 and result.samples.simulations == ev.calls
    for i, k in enumerate(keys):
        assert s["mean"][i] == pytest.approx(TRUTH[k], rel=0.05), (k, s["mean"][i])
        lo, hi = s["interval"][i]
        assert lo <= TRUTH[k] <= hi, (k, lo, hi)
        assert s["identifiability"][i] < 0.5, (k, s["identifiability"][i])
    print(f"\n{len(keys)} parameters: {ev.calls} simulations, {result.iterations} iterations, converged {result.converged}")


def test_a_parameter_the_curve_ignores_is_reported_unidentified(tmp_path):
    # The curve does not depend on z: its posterior is its prior (uniform on
    # [0, 1], spread 1/√12), so identifiability = posterior/prior spread ≈ 1
    # (> 0.7 allowed for the scatter of a weighted sample), while k and f
    # stay identified (< 0.5).
    result, _ = _fit(tmp_path, ["k", "f", "z"], 200)
    ident = dict(zip(result.keys, result.summary["identifiability"]))
    assert ident["z"] > 0.7 and ident["k"] < 0.5 and ident["f"] < 0.5, ident


def test_gaussian_process_optimisation_finds_the_truth(tmp_path):
    # The comparison method on the same problem (2 parameters, 40 runs): the
    # best run within 2% of the truth, the surrogate posterior's mean within
    # 5% and its 95% interval around the truth.
    result, ev = _fit(tmp_path, ["k", "f"], 40, method="gaussian_process")
    assert ev.calls == 40
    best = result.samples.u[result.best]
    s = result.summary
    for i, (k, p) in enumerate(zip(result.keys, result.summary["map"])):
        assert p == pytest.approx(TRUTH[k], rel=0.02), (k, p)
        assert s["mean"][i] == pytest.approx(TRUTH[k], rel=0.05)
        assert s["interval"][i][0] <= TRUTH[k] <= s["interval"][i][1], (k, s["interval"][i])
    assert best.shape == (2,)


ROOT = Path(__file__).resolve().parents[2]
#: examples/fit: the tiny sample and the fit of its bonds (docs/calibration.md).
BASE = (ROOT / "examples" / "fit" / "tiny_sample.toml").read_text()
#: The truth of the end-to-end fit, away from the defaults (10.8e6 N/m, 1500 N).
REAL_TRUTH = {"bond_law.tensile_stiffness": 2.0e7, "criterion.tensile_strength": 2200.0}
REAL_SPEC = (ROOT / "examples" / "fit" / "fit_tiny_sample.toml").read_text().replace(
    "tiny_sample.toml", "base.toml").replace("measured_tiny_sample.csv", "measured.csv")


def _real_problem_files(tmp_path):
    """base.toml, spec.toml and a placeholder measured.csv (for the refusals)."""
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "spec.toml").write_text(REAL_SPEC)
    (tmp_path / "measured.csv").write_text("displacement_m,force_N\n0.0,0.0\n1e-5,100.0\n2e-5,200.0\n")


def _real_problem(tmp_path):
    """base.toml, spec.toml and measured.csv: the curve of grainlink itself at REAL_TRUTH, 2% noise added."""
    _real_problem_files(tmp_path)
    from grainlink.fit_runs import ScenarioEvaluator, _read_series
    from grainlink.runner import run_scenario

    run_scenario(ScenarioEvaluator(tmp_path / "base.toml").scenario_for(REAL_TRUTH), tmp_path / "truth")  # grainlink run
    curves = _read_series(tmp_path / "truth" / "series.csv")
    x, y = curves["platen1_displacement_m"], curves["platen1_force_N"]
    y = y + 0.02 * np.max(y) * np.random.default_rng(5).standard_normal(len(y))
    (tmp_path / "measured.csv").write_text("displacement_m,force_N\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(x, y)))


@pytest.fixture(scope="module")
def real_fit(tmp_path_factory):
    """The real problem fitted once by the CLI with --workers 2 (a LocalCluster
    of 2 worker processes): the folder and its problem's folder."""
    tmp = tmp_path_factory.mktemp("real-fit")
    _real_problem(tmp)
    out = tmp / "fit"
    r = CliRunner().invoke(app, ["fit", str(tmp / "spec.toml"), "--out", str(out), "--workers", "2"])
    assert r.exit_code == 0, r.output
    return tmp, out


def _numbers(out: Path) -> dict:
    """fit.json without what may differ between two runs of the same fit (the version)."""
    info = json.loads((out / "fit.json").read_text())
    info.pop("grainlink_version")
    return info


def test_a_fit_of_real_runs_recovers_the_bond_parameters(real_fit):
    # Curves of grainlink itself (the truth above, 2% noise) fitted by the
    # CLI on 2 workers: the filter's stop rule met within the spec's budget
    # (288), both parameters within 5% of the truth and the truth inside
    # each 95% interval, as issue 19 asks of every fit. Reference: the exact
    # posterior of this measurement on a 51 × 49 grid of runs (bench/journal.md,
    # 2026-12-22) is k 1.927e7 ± 4.9e5 N/m (95%: 1.839e7 – 2.015e7), f 2 166 ±
    # 23 N (2 124 – 2 208): the truth inside, near the upper end of k's interval
    # (this noise realisation pulls the curve's slope down by 1.5 σ). Without
    # the simulator's scatter in the misfit (fit_scatter) the filter's
    # interval was a third too narrow and left the truth out.
    tmp_path, out = real_fit
    info = json.loads((out / "fit.json").read_text())
    assert info["converged"], info["notes"]
    for key, truth in REAL_TRUTH.items():
        p = info["parameters"][key]
        assert p["mean"] == pytest.approx(truth, rel=0.05), (key, p)
        lo, hi = p["interval_95"]
        assert lo <= truth <= hi, (key, p)
        assert p["identified"]
    assert info["simulations"] <= 288
    # The scatter measured: the last two measured points are past the bonds' rupture
    # (the curve falls from 18 to 2.5 kN) and scatter from run to run; before the peak
    # the response is smooth, s_i below 10% of the noise.
    scatter = np.array(info["measured"][0]["simulator_scatter"]) / info["measured"][0]["sigma"]
    assert np.all(scatter[:-3] < 0.1) and np.max(scatter[-2:]) > 0.3, scatter


def test_a_fit_of_real_runs_writes_a_campaigns_outputs_and_resumes(real_fit):
    # Every output written, the runs a campaign's (campaign.json,
    # runs.parquet with each run's summary.json scalars, on both workers);
    # material.toml usable by another command; the same command again runs
    # nothing new and rewrites the same table and fit.
    tmp_path, out = real_fit
    info = json.loads((out / "fit.json").read_text())
    for f in ("material.toml", "fit.png", "posterior.png", "convergence.png", "runs.csv", "runs.parquet", "samples.csv"):
        assert (out / f).is_file(), f
    runs = sorted(p.name for p in (out / "runs").iterdir())
    assert len(runs) == info["simulations"] and all(not n.startswith(".") for n in runs)
    table = pq.read_table(out / "runs.parquet").to_pylist()
    assert sorted(r["run_id"] for r in table) == runs
    assert {r["status"] for r in table} == {"ok"} and len({r["worker"] for r in table}) == 2
    assert all(r["platens.1.peak_force_N"] > 0 for r in table)  # summary.json's scalars, as in a campaign
    campaign = json.loads((out / "campaign.json").read_text())
    assert campaign["spec"]["kind"] == "fit" and sorted(r["run_id"] for r in campaign["runs"]) == runs
    mat = gl.materials.BondMaterial.load(out / "material.toml")
    assert mat.criterion.tensile_strength == pytest.approx(info["parameters"]["criterion.tensile_strength"]["mean"])
    assert mat.bond_law.type == "linear_softening" and mat.bond_law.fracture_energy == 0.2  # the base's law, kept
    r = CliRunner().invoke(app, ["doublet", "traction", "--material", str(out / "material.toml"), "--out", str(tmp_path / "dt")])
    assert r.exit_code == 0, r.output
    before = (out / "runs.csv").read_text()
    mtimes = {p.name: (p / "series.csv").stat().st_mtime_ns for p in (out / "runs").iterdir()}
    r = CliRunner().invoke(app, ["fit", str(tmp_path / "spec.toml"), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert (out / "runs.csv").read_text() == before
    assert {p.name: (p / "series.csv").stat().st_mtime_ns for p in (out / "runs").iterdir()} == mtimes
    assert json.loads((out / "fit.json").read_text())["parameters"] == info["parameters"]


def test_a_fit_interrupted_then_resumed_on_one_worker_gives_the_fit_of_two(real_fit):
    # Runs are deterministic (bitwise the same on any worker) and the methods
    # see the results in the order of their points, whichever worker finished
    # first. A fit on one worker stopped (KeyboardInterrupt, as Ctrl-C) after
    # its first iteration keeps that iteration's runs; the same command again
    # runs only the rest (the first runs' folders untouched) and must end
    # with the run ids and the fit.json, to the last digit, of the
    # uninterrupted fit on two workers (real_fit).
    tmp_path, two = real_fit
    out = tmp_path / "fit-one"

    def stop(h):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        Fit.load(tmp_path / "spec.toml").run(out, workers=1, progress=stop)
    first = {p.name: (p / "series.csv").stat().st_mtime_ns for p in (out / "runs").iterdir()}
    assert 0 < len(first) < json.loads((two / "fit.json").read_text())["simulations"]
    assert not (out / "fit.json").exists()
    r = CliRunner().invoke(app, ["fit", str(tmp_path / "spec.toml"), "--out", str(out), "--workers", "1"])
    assert r.exit_code == 0, r.output
    assert {n: (out / "runs" / n / "series.csv").stat().st_mtime_ns for n in first} == first
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(p.name for p in (two / "runs").iterdir())
    assert _numbers(out) == _numbers(two)


def test_an_unreachable_scheduler_exits_2_before_anything_is_written(tmp_path, monkeypatch):
    # Nothing listens on a port just freed: the fit is refused (exit 2, the
    # address named) before it writes its folder. The time it tries to
    # connect is cut from 20 s to 1 s for the test (the same code path).
    import socket

    import grainlink.campaign

    monkeypatch.setattr(grainlink.campaign, "CONNECT_TIMEOUT", "1s")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    _real_problem_files(tmp_path)
    out = tmp_path / "fit"
    r = CliRunner().invoke(app, ["fit", str(tmp_path / "spec.toml"), "--out", str(out), "--scheduler",
                                 f"tcp://127.0.0.1:{port}"])
    assert r.exit_code == 2, r.output
    assert f"cannot reach a Dask scheduler at tcp://127.0.0.1:{port}" in r.output and "Traceback" not in r.output
    assert not out.exists()
    r = CliRunner().invoke(app, ["fit", str(tmp_path / "spec.toml"), "--out", str(out), "--workers", "0"])
    assert r.exit_code == 2 and "invalid --workers: got 0" in r.output, r.output
    assert not out.exists()


def test_a_fit_folder_of_the_sequential_runner_is_refused_not_mixed(tmp_path):
    # Before fits ran as campaigns their run ids were another digest and
    # runs.csv another table: such a folder (fit_spec.json without
    # runs_format) is refused with exit 2, not continued with runs of two kinds.
    from grainlink.fit_outputs import mark

    _real_problem_files(tmp_path)
    out = tmp_path / "fit"
    out.mkdir()
    mark(out, Fit.load(tmp_path / "spec.toml").spec)
    m = json.loads((out / "fit_spec.json").read_text())
    del m["runs_format"]
    (out / "fit_spec.json").write_text(json.dumps(m))
    r = CliRunner().invoke(app, ["fit", str(tmp_path / "spec.toml"), "--out", str(out)])
    assert r.exit_code == 2 and "written before fits ran as campaigns" in r.output, r.output
    assert os.listdir(out) == ["fit_spec.json"]


def test_a_campaign_refuses_a_fit_folder(real_fit):
    # A fit's folder is a campaign's (campaign.json, runs.parquet), of kind
    # fit: grainlink campaign does not add its own runs to it.
    tmp_path, out = real_fit
    (tmp_path / "c.toml").write_text('[campaign]\nbase = "base.toml"\n[grid]\n"criterion.tensile_strength" = [2000.0]\n')
    with pytest.raises(InputError, match="holds a fit"):
        gl.Campaign.load(tmp_path / "c.toml").run(out, log=lambda m: None)


@pytest.mark.parametrize("edit, named", [
    (lambda s: s.replace("budget = 288", "budget = 288\nbudgets = 3"), "fit.budgets"),
    (lambda s: s.replace("[5e6, 5e7]", "[5e7, 5e6]"), '"bond_law.tensile_stiffness"'),
    (lambda s: s.replace("[5e6, 5e7]", "[-1e6, 5e7]"), '"bond_law.tensile_stiffness"'),
    (lambda s: s.replace("[1000.0, 4000.0]", "[1000.0, nan]"), '"criterion.tensile_strength"'),
    (lambda s: s.replace('"criterion.tensile_strength"', '"criterion.tensile_strenght"'), '"criterion.tensile_strenght"'),
    (lambda s: s.replace('y = "force_N"', 'y = "load_N"'), "fit.measured.0.y"),
    (lambda s: s.replace('simulated_y = "platen1_force_N"', 'simulated_y = "platen7_force_N"'), "fit.measured.0.simulated_y"),
    (lambda s: s.replace("noise = 0.02", "noise = -0.02"), "fit.measured.0.noise"),
    (lambda s: s.replace("seed = 1", 'method = "grid"'), "fit.method"),
    (lambda s: s.replace('until = "all"', 'until = "all"\nset = { "sample.defekt" = 2 }'), "sample.defekt"),
    (lambda s: s.replace("[5e6, 5e7]", '{ prior = "lognormal", median = 1e7 }'), '"bond_law.tensile_stiffness".sigma'),
    (lambda s: s.replace('[parameters]', '[parameters]\n"output.vtk" = [0.0, 1.0]'), '"output.vtk"'),
])
def test_bad_specs_exit_2_naming_the_key_before_any_run(tmp_path, edit, named):
    # Each edit makes the spec invalid; the CLI refuses it with exit code 2, a
    # message naming the key, and writes nothing (no run started).
    _real_problem_files(tmp_path)
    (tmp_path / "spec.toml").write_text(edit(REAL_SPEC))
    out = tmp_path / "fit"
    r = CliRunner().invoke(app, ["fit", str(tmp_path / "spec.toml"), "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert named in r.output and "Traceback" not in r.output, r.output
    assert not out.exists()


def test_a_measured_file_with_a_non_finite_value_is_refused(tmp_path):
    _real_problem_files(tmp_path)
    (tmp_path / "measured.csv").write_text("displacement_m,force_N\n0.0,0.0\n1e-5,100.0\n2e-5,inf\n3e-5,300.0\n")
    with pytest.raises(InputError, match=r"fit\.measured\.0\.curve.*line 4.*force_N"):
        Fit.load(tmp_path / "spec.toml").prepare()


def test_the_filter_posterior_matches_the_exact_one_on_a_grid(tmp_path):
    # An independent method: with 2 parameters the posterior exp(−χ²/2) on a
    # uniform prior can be computed on a 401 × 401 grid over the prior. The
    # filter's mean must lie within 0.5 posterior std of the grid's, and its
    # std within 30% of the grid's (a weighted sample of ~50 effective runs
    # estimates a std to about 1/√(2·50) = 10%, three of those allowed).
    from grainlink.fit_methods import chi_square

    result, _ = _fit(tmp_path, ["k", "f"], 200)
    spec = Fit.from_dict(_spec(["k", "f"], 200), tmp_path).spec
    k = np.linspace(*PRIORS["k"], 401)[:, None, None]
    f = np.linspace(*PRIORS["f"], 401)[None, :, None]
    y = k * X / (1 + (k * X / f) ** 3) ** (1 / 3) * (TRUTH["r"] + (1 - TRUTH["r"]) / (1 + (X / TRUTH["s"]) ** 6))
    meas = spec.measured[0]
    chi2 = np.sum(((y - meas.y) / meas.sigma) ** 2, axis=-1)
    assert chi_square(meas, y[200, 200]) == pytest.approx(chi2[200, 200])
    w = np.exp(-(chi2 - chi2.min()) / 2)
    w /= w.sum()
    for i, grid in enumerate((np.broadcast_to(k[..., 0], w.shape), np.broadcast_to(f[..., 0], w.shape))):
        mean = float((w * grid).sum())
        std = float(np.sqrt((w * (grid - mean) ** 2).sum()))
        assert abs(result.summary["mean"][i] - mean) < 0.5 * std, (i, result.summary["mean"][i], mean, std)
        assert result.summary["std"][i] == pytest.approx(std, rel=0.3), (i, result.summary["std"][i], std)


def test_two_measured_tests_fitted_jointly_with_failed_runs_recorded(tmp_path):
    # Two tests of the same material (softening at s = 1.6 mm and, by `set`,
    # at 2.0 mm), the misfits summed; the model fails (raises) for k above
    # 3.5e6 N/m, a region of the prior: those runs have zero weight, are
    # recorded as failed, and the fit still recovers k and f within 5% with
    # the truth inside the 95% intervals; a lognormal prior on f.
    truth2 = dict(TRUTH, s=2.0e-3)
    y2 = synthetic_curve(truth2)["force_N"]
    y2 = y2 + 0.02 * np.max(y2) * np.random.default_rng(2).standard_normal(len(X))
    (tmp_path / "second.csv").write_text("displacement_m,force_N\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(X, y2)))
    _measured(tmp_path)
    spec = _spec(["k", "f"], 200)
    spec["fit"]["measured"].append(dict(spec["fit"]["measured"][0], curve="second.csv", set={"s": 2.0e-3}))
    spec["parameters"]["f"] = {"prior": "lognormal", "median": 1300.0, "sigma": 0.4}

    def model(p):
        if p["k"] > 3.5e6:
            raise RuntimeError("the model breaks here")
        return synthetic_curve(p)

    ev = FunctionEvaluator(model, keys=list(PRIORS))
    result = Fit.from_dict(spec, tmp_path, evaluator=ev).run()
    s = result.summary
    assert result.samples.simulations == ev.calls <= 200
    assert "failed" in result.samples.status and all(result.weights[i] == 0 for i, st in enumerate(result.samples.status) if st != "ok")
    for i, k in enumerate(["k", "f"]):
        assert s["mean"][i] == pytest.approx(TRUTH[k], rel=0.05), (k, s["mean"][i])
        assert s["interval"][i][0] <= TRUTH[k] <= s["interval"][i][1], (k, s["interval"][i])


def test_a_fit_whose_every_run_fails_says_so(tmp_path):
    # No run to weigh: a clear error quoting the first run's, not a NaN posterior.
    _measured(tmp_path)

    def broken(p):
        raise RuntimeError("no convergence")

    with pytest.raises(InputError, match="every run so far failed.*no convergence"):
        Fit.from_dict(_spec(["k", "f"], 48), tmp_path, evaluator=FunctionEvaluator(broken)).run()


def test_a_fit_over_a_material_test_recovers_the_bonds_compressive_stiffness(tmp_path):
    # [fit] test/sample (no base scenario): the ucs curve (axial stress
    # against axial strain, curve.csv's columns) of grainlink's own ucs at a
    # compressive stiffness of 2.6e8 N/m (the paper's 2e8, MODEL.md §3,
    # moved) is fitted by Gaussian-process optimisation in 10 runs on 2
    # workers: the estimate within 2% of the truth, the truth within the 95%
    # interval, each run a material test's folder (curve.csv, manifest.json).
    from grainlink import laws
    from grainlink.material_tests import load_sample
    from grainlink.materials import BondMaterial

    truth = 2.6e8
    (tmp_path / "sample.toml").write_text('[sample]\ngenerator = "triangular_rows"\nrows = [10, 9, 10, 9, 10, 9, 10, 9]\n')
    smp, _ = load_sample(tmp_path / "sample.toml")
    c = gl.tests.ucs(smp, BondMaterial(bond_law=laws.LinearElasticBrittle(compressive_stiffness=truth))).curve
    (tmp_path / "measured.csv").write_text("strain,stress_Pa\n" + "".join(
        f"{float(a)!r},{float(b)!r}\n" for a, b in zip(c["axial_strain"], c["axial_stress_Pa"])))
    (tmp_path / "fit.toml").write_text(
        '[fit]\ntest = "ucs"\nsample = "sample.toml"\nbudget = 10\nmethod = "gaussian_process"\n\n[[fit.measured]]\n'
        'curve = "measured.csv"\nx = "strain"\ny = "stress_Pa"\nsimulated_x = "axial_strain"\nsimulated_y = "axial_stress_Pa"\n\n'
        '[parameters]\n"bond_law.compressive_stiffness" = [1.0e8, 4.0e8]\n')
    out = tmp_path / "out"
    r = CliRunner().invoke(app, ["fit", str(tmp_path / "fit.toml"), "--out", str(out), "--workers", "2"])
    assert r.exit_code == 0, r.output
    p = json.loads((out / "fit.json").read_text())["parameters"]["bond_law.compressive_stiffness"]
    assert p["mean"] == pytest.approx(truth, rel=0.02), p
    assert p["interval_95"][0] <= truth <= p["interval_95"][1], p
    for run in (out / "runs").iterdir():
        assert (run / "curve.csv").is_file() and json.loads((run / "manifest.json").read_text())["test"] == "ucs"
    # A spec with a base scenario and a test is refused, naming the key.
    (tmp_path / "fit.toml").write_text((tmp_path / "fit.toml").read_text().replace('[fit]\n', '[fit]\nbase = "x.toml"\n'))
    r = CliRunner().invoke(app, ["fit", str(tmp_path / "fit.toml"), "--out", str(tmp_path / "out2")])
    assert r.exit_code == 2 and "fit.base: given with fit.test" in r.output, r.output
