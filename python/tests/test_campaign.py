"""Campaigns on Dask (docs/campaigns.md): the guarantees of issue #18, each on
a real LocalCluster of 2 worker processes (one shared by the module: its
start-up is the cost), or on a scheduler and a worker started as separate
processes. The runs are the paper's 33-disc sample stopped after a few
thousand steps (about 0.1 s each)."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import tomli_w

import grainlink as gl
from grainlink.campaign_report import report, summary, weibull_fit

ROOT = Path(__file__).resolve().parents[2]
INTACT = (ROOT / "examples" / "delenne2002_intact.toml").read_text()
DASK = Path(sys.executable).parent / "dask" if (Path(sys.executable).parent / "dask").is_file() else shutil.which("dask")


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "grainlink.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=240, **kw)


def base(folder: Path, steps: int = 1500, name: str = "base.toml", stop: str = "") -> Path:
    """The paper's intact sample stopped after ``steps`` steps (``stop``:
    the [stop] table, by default the example's with max_steps added)."""
    text = INTACT.replace("[stop]\n", f"[stop]\nmax_steps = {steps}\n") if not stop else \
        INTACT.split("[stop]")[0] + stop + "\n[output]\nevery = 500\n"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(text.replace("every = 200", "every = 500"))
    return folder / name


def spec(folder: Path, body: str, name: str = "c.toml", base_name: str = "base.toml") -> Path:
    p = folder / name
    p.write_text(f'[campaign]\nname = "test"\nbase = "{base_name}"\n' + body)
    return p


def rows(out: Path) -> dict:
    return {r["run_id"]: r for r in pq.read_table(out / "runs.parquet").to_pylist()}


@pytest.fixture(scope="module")
def by_hand():
    """A scheduler and a worker started as separate processes, as a user
    does by hand (docs/campaigns.md); started with the module's cluster so
    that both boot while the first tests run."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched = subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([DASK, "worker", address, "--no-nanny", "--nthreads", "1", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    yield address
    for p in (worker, sched):
        p.terminate()
    for p in (worker, sched):
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()


@pytest.fixture(scope="module")
def client(by_hand):
    from distributed import Client, LocalCluster
    import logging

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture
def two(client):
    client.wait_for_workers(2, timeout=60)
    return client


def test_dry_run_prints_every_run_and_writes_nothing(tmp_path):
    base(tmp_path)
    s = spec(tmp_path, 'replicates = 2\n[grid]\n"sample.defect" = [12, 13]\n"friction.default" = [0.1, 0.3]\n')
    r = cli("campaign", s, "--dry-run", "--out", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    # 2 defects × 2 frictions × 2 seeds: 8 runs, a header and the column names.
    assert "8 runs" in lines[0] and lines[1].split() == ["run_id", "sample.defect", "friction.default", "seed"]
    table = [line.split() for line in lines[2:]]
    assert len(table) == 8 and len({t[0] for t in table}) == 8, "8 distinct run ids"
    assert [t[1:] for t in table[:2]] == [["12", "0.1", "0"], ["12", "0.1", "1"]]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("body, message", [
    ('[grid]\n"sample.defekt" = [12]\n', 'grid."sample.defekt": the scenario has no key sample.defekt'),
    ('[grid]\n"platens.4.velocity" = [[0.0, -0.01]]\n', "platens is an array of 2"),
    ('[grid]\n"friction.default" = ["high"]\n', "friction.default: got 'high'"),
    ('[grid]\n"sample.defect" = []\n', 'grid."sample.defect": got [], expected a non-empty array'),
    ('replicate = 3\n', "campaign.replicate: unknown key; did you mean 'replicates'?"),
    ('[design]\nmethod = "sobol"\ncount = 8\n"damping.local_damping" = [0.5, 2.0]\n', "[design]: point "),
    ('[design]\nmethod = "grid"\ncount = 8\n"damping.local_damping" = [0.5, 0.9]\n', "design.method: got \"grid\""),
])
def test_a_bad_campaign_is_refused_naming_the_key(tmp_path, body, message):
    # Each refused at load, before any run, naming the key as the file
    # spells it (and the scenario's own message for a value it refuses).
    base(tmp_path)
    with pytest.raises(gl.InputError) as e:
        gl.Campaign.load(spec(tmp_path, body))
    assert message in str(e.value), str(e.value)


def test_a_folder_of_other_files_and_bad_options_are_refused_before_any_cluster_starts(tmp_path):
    # --out must be new, empty or a campaign's folder (docs/campaigns.md);
    # a refusal writes nothing and starts no cluster (it fails fast).
    base(tmp_path)
    c = gl.Campaign.load(spec(tmp_path, '[grid]\n"sample.defect" = [12]\n'))
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(gl.InputError, match="already holds files \\(notes.txt\\) and no campaign"):
        c.run(tmp_path / "other", log=lambda m: None)
    assert os.listdir(tmp_path / "other") == ["notes.txt"]
    for kw, message in (({"workers": 0}, "invalid --workers: got 0"), ({"threads_per_run": 0}, "invalid --threads-per-run: got 0")):
        with pytest.raises(gl.InputError, match=message):
            c.run(tmp_path / "new", log=lambda m: None, **kw)
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("method", ["sobol", "lhs", "halton", "random"])
def test_a_design_spreads_its_points_over_the_ranges(tmp_path, method):
    # scipy.stats.qmc's designs scaled to the ranges: every point inside, the
    # same points for the same design seed. A Latin hypercube, and a
    # scrambled Sobol sequence of 2^3 points (a (0, 3, 1)-net in each
    # coordinate), put exactly one point in each eighth of each range; a
    # range of two integers gives integers.
    base(tmp_path)
    body = f'[design]\nmethod = "{method}"\ncount = 8\n"damping.local_damping" = [0.2, 0.6]\n"output.every" = [100, 107]\n'
    points = gl.Campaign.load(spec(tmp_path, body)).spec.design["points"]
    again = gl.Campaign.load(spec(tmp_path, body, name="again.toml")).spec.design["points"]
    assert points == again and len(points) == 8
    x = np.array([p["damping.local_damping"] for p in points])
    assert np.all((0.2 <= x) & (x <= 0.6)) and all(isinstance(p["output.every"], int) and 100 <= p["output.every"] <= 107 for p in points)
    if method in ("sobol", "lhs"):
        assert sorted(np.floor((x - 0.2) / 0.4 * 8).astype(int)) == list(range(8))
        assert sorted(p["output.every"] for p in points) == list(range(100, 108)), "one integer a stratum"


def test_a_design_names_its_first_offending_point_and_the_cli_exits_2(tmp_path):
    # damping.local_damping must be < 1 (docs/scenario.md): a Sobol design over
    # [0.5, 2.0] has points above 1; the first one is named, with its value.
    base(tmp_path)
    s = spec(tmp_path, '[design]\nmethod = "sobol"\ncount = 8\n"damping.local_damping" = [0.5, 2.0]\n')
    c = spec(tmp_path, '[design]\nmethod = "sobol"\ncount = 8\n"damping.local_damping" = [0.5, 0.9]\n', name="ok.toml")
    points = gl.Campaign.load(c).spec.design["points"]
    u = [(p["damping.local_damping"] - 0.5) / 0.4 for p in points]  # the unit-cube samples, the same for both ranges
    first = next(k for k, x in enumerate(u) if 0.5 + 1.5 * x >= 1)
    r = cli("campaign", s, "--out", tmp_path / "out")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert f"point {first + 1} of 8 (damping.local_damping = " in r.stderr and "invalid scenario key damping.local_damping" in r.stderr, r.stderr
    assert not (tmp_path / "out").exists(), "nothing written"
    assert all(0.5 <= p["damping.local_damping"] <= 0.9 for p in points) and len({p["damping.local_damping"] for p in points}) == 8


def test_a_campaign_is_resumable_and_a_new_grid_value_runs_only_its_runs(two, tmp_path):
    base(tmp_path)
    out = tmp_path / "out"
    s = spec(tmp_path, 'replicates = 2\n[grid]\n"sample.defect" = [12, 13]\n')
    st = gl.Campaign.load(s).run(out, client=two, plot=False, log=lambda m: None)
    first = rows(out)
    assert len(st.todo) == 4 and len(first) == 4 and all(r["status"] == "ok" for r in first.values())
    assert {(r["sample.defect"], r["seed"]) for r in first.values()} == {(12, 0), (12, 1), (13, 0), (13, 1)}
    stamp = {i: (out / "runs" / i / "state.json").stat().st_mtime_ns for i in first}
    # The same command again: nothing to run, the rows as they were.
    st = gl.Campaign.load(s).run(out, client=two, plot=False, log=lambda m: None)
    assert st.todo == [] and rows(out) == first
    # A third defect: only its 2 runs.
    s = spec(tmp_path, 'replicates = 2\n[grid]\n"sample.defect" = [12, 13, 18]\n')
    st = gl.Campaign.load(s).run(out, client=two, log=lambda m: None)
    now = rows(out)
    assert sorted(r.values["sample.defect"] for r in st.todo) == [18, 18]
    assert len(now) == 6 and {i: now[i] for i in first} == first
    assert {i: (out / "runs" / i / "state.json").stat().st_mtime_ns for i in first} == stamp, "not run again"
    # The same summary in the row as in the run's summary.json (the watched platen, 1).
    for i, r in now.items():
        sm = json.loads((out / "runs" / i / "summary.json").read_text())
        assert r["platens.1.peak_force_N"] == sm["platens"][1]["peak_force_N"] > 0 and r["steps"] == sm["steps"] == 1500
    # The report: mean over the replicates of a defect, as numpy computes it from the table.
    s12 = [r["platens.1.peak_force_N"] for r in now.values() if r["sample.defect"] == 12]
    g = next(g for g in summary(out)["table"] if g["group"] == {"sample.defect": "12"})
    assert g["platens.1.peak_force_N"]["mean"] == pytest.approx(np.mean(s12), rel=1e-12) and g["runs"] == 2
    text = report(out)
    assert "peak force (N): platens.1.peak_force_N" in text and (out / "campaign.png").stat().st_size > 10_000
    assert "no Weibull fit" in text, "two replicates: too few for a fit"


def test_weibull_fit_recovers_the_modulus_and_scale_of_a_known_law():
    # 400 strengths drawn from a Weibull law of modulus 8 and scale 3000 N:
    # the maximum likelihood fit's modulus has a standard deviation of about
    # 0.78 m / sqrt(n) = 0.31 (Thoman, Bain & Antle 1969), so within 10%; the
    # scale's about 0.02 × 3000 / 8 ... within 2%.
    from scipy import stats

    x = stats.weibull_min.rvs(8.0, scale=3000.0, size=400, random_state=np.random.default_rng(1))
    fit = weibull_fit(list(x))
    assert fit["n"] == 400 and fit["modulus"] == pytest.approx(8.0, rel=0.1) and fit["scale"] == pytest.approx(3000.0, rel=0.02)
    assert weibull_fit(list(x[:4])) is None, "fewer than 5: no fit"
    assert weibull_fit([2500.0] * 9) is None, "no scatter: the modulus is unbounded"


def test_every_run_writes_a_summary_of_its_curve(tmp_path):
    # summary.json of grainlink run on the paper's intact sample to ruin:
    # the watched platen's peak and the travel at it are those of the
    # series.csv row of largest force; its initial stiffness lies between the
    # independent static linear solves (analysis.static_stiffness) with
    # frictionless and no-slip platens, as the reproduction's does (2% margin
    # for the geometric softening of the 10-50% fitting window,
    # test_reproduce.py); the bottom platen does not move: no stiffness.
    from grainlink.analysis import static_stiffness
    from grainlink.reproduce import NO_SLIP_STIFFNESS

    res = gl.Scenario.load(ROOT / "examples" / "delenne2002_intact.toml").run(out=tmp_path)
    sm = json.loads((tmp_path / "summary.json").read_text())
    s, m = res.series, res.manifest
    k = int(np.argmax(s["platen1_force_N"]))
    top = sm["platens"][1]
    assert sm["watched_platen"] == 1 and sm["stopped_by"] == m["stopped_by"] == "force_drop" and sm["status"] == "finished"
    assert top["peak_force_N"] == s["platen1_force_N"][k] and top["travel_at_peak_m"] == s["platen1_displacement_m"][k]
    free = static_stiffness(gl.samples.delenne2002())
    held = static_stiffness(gl.samples.delenne2002(), platen_tangential_stiffness=NO_SLIP_STIFFNESS)
    assert 0.98 * free <= top["stiffness_N_per_m"] <= 1.02 * held
    assert sm["platens"][0]["stiffness_N_per_m"] is None and sm["platens"][0]["travel_at_peak_m"] == 0.0
    assert sm["broken_bonds"] == s["broken_bonds"][-1] == len(res.events["bond_id"]) > 0 and sm["bonds"] == 77
    assert sm["steps"] == m["steps"] and sm["energy_balance_error_J"] == s["energy_balance_error_J"][-1]
    assert 0 < sm["wall_time_s"] and sm["simulated_time_s"] == m["simulated_time_s"]


def test_the_report_fits_a_weibull_law_to_each_group_of_five_replicates_or_more(tmp_path):
    # A campaign folder written by the table's own writer: two groups of a
    # varied key, 6 and 3 replicates of scattered strengths. The report gives
    # the group statistics as numpy computes them, a fit for the group of 6
    # (the same as weibull_fit of its values) and none for the group of 3.
    from grainlink.campaign_table import write_table
    from grainlink.io import write_json

    rng = np.random.default_rng(3)
    strengths = {0.1: list(2000 + 300 * rng.random(6)), 0.3: list(2500 + 300 * rng.random(3))}
    rows = [{"run_id": f"{k:016x}", "damping.local_damping": d, "seed": i, "status": "ok", "error": None, "watched_platen": 1,
             "platens.1.peak_force_N": f, "broken_bonds": 10 + i}
            for k, (d, i, f) in enumerate((d, i, f) for d, fs in strengths.items() for i, f in enumerate(fs))]
    rows.append({"run_id": "f" * 16, "damping.local_damping": 0.1, "seed": 9, "status": "failed", "error": "boom"})
    write_table(tmp_path, ["run_id", "damping.local_damping", "seed", "status", "error", "watched_platen",
                           "platens.1.peak_force_N", "broken_bonds"], rows)
    write_json(tmp_path / "campaign.json", {"spec": {"name": "synthetic", "keys": ["damping.local_damping"]}, "runs": []})
    s = summary(tmp_path)
    assert s["counts"] == {"ok": 9, "failed": 1}
    g = {x["group"]["damping.local_damping"]: x for x in s["table"]}
    assert g["0.1"]["runs"] == 6 and g["0.1"]["platens.1.peak_force_N"]["std"] == pytest.approx(np.std(strengths[0.1], ddof=1), rel=1e-12)
    assert g["0.3"]["platens.1.peak_force_N"]["max"] == max(strengths[0.3])
    (fit,) = s["weibull"]
    assert fit["group"] == {"damping.local_damping": "0.1"} and fit == {**fit, **weibull_fit(strengths[0.1])}
    text = report(tmp_path)
    assert "Weibull fit of platens.1.peak_force_N" in text and f"{fit['modulus']:.4g}" in text
    assert (tmp_path / "campaign.png").is_file()


def _grains_csv(path: Path) -> None:
    s = gl.samples.delenne2002()
    path.write_text("id,x_m,y_m,radius_m\n" + "".join(f"{i},{float(x)!r},{float(y)!r},{float(r)!r}\n" for i, ((x, y), r) in
                                                       enumerate(zip(s.positions, s.radii))))


def test_a_run_that_raises_is_recorded_failed_and_the_others_finish(two, tmp_path):
    # Two runs read their grains from a.csv and b.csv; b.csv is removed after
    # the campaign was checked: that run fails (its message names the file),
    # the other finishes. Put back, --retry-failed runs it and only it.
    text = INTACT.replace('generator = "delenne2002"', 'generator = "file"\ngrains = "a.csv"')
    (tmp_path / "file.toml").write_text(text.replace("[stop]\n", "[stop]\nmax_steps = 1000\n"))
    _grains_csv(tmp_path / "a.csv")
    _grains_csv(tmp_path / "b.csv")
    s = spec(tmp_path, '[grid]\n"sample.grains" = ["a.csv", "b.csv"]\n', base_name="file.toml")
    c = gl.Campaign.load(s)
    (tmp_path / "b.csv").unlink()
    out = tmp_path / "out"
    c.run(out, client=two, plot=False, log=lambda m: None)
    by = {r["sample.grains"]: r for r in rows(out).values()}
    assert by["a.csv"]["status"] == "ok" and by["a.csv"]["steps"] == 1000
    assert by["b.csv"]["status"] == "failed" and "b.csv" in by["b.csv"]["error"]
    assert by["b.csv"]["steps"] is None and not (out / "runs" / by["b.csv"]["run_id"]).exists()
    assert sorted(os.listdir(out / "runs")) == [by["a.csv"]["run_id"]], "no partial folder left"
    _grains_csv(tmp_path / "b.csv")
    assert gl.Campaign.load(s).run(out, client=two, plot=False, log=lambda m: None).todo == [], "failed: kept without --retry-failed"
    st = gl.Campaign.load(s).run(out, client=two, plot=False, retry_failed=True, log=lambda m: None)
    assert [r.values for r in st.todo] == [{"sample.grains": "b.csv"}]
    after = {r["sample.grains"]: r for r in rows(out).values()}
    assert after["b.csv"]["status"] == "ok" and after["a.csv"] == by["a.csv"]


def test_a_run_that_diverges_is_recorded_diverged_with_its_outputs(two, by_hand, tmp_path):
    # The upper platen at 300 m/s makes contacts stiff enough to lower the
    # stable step below dt within ~100 steps: the engine stops the run
    # (SimulationError, grainlink run's exit 3). Its row says diverged with
    # the engine's message, its folder holds the outputs up to there; the
    # command exits 3 (on the scheduler started by hand: no cluster to start).
    base(tmp_path)
    s = spec(tmp_path, '[grid]\n"platens.1.velocity" = [[0.0, -0.01], [0.0, -300.0]]\n')
    r = cli("campaign", s, "--out", tmp_path / "out", "--scheduler", by_hand, "--quiet")
    assert r.returncode == 3 and "1 of 2 runs failed or diverged" in r.stderr and "--retry-failed" in r.stderr, r.stderr
    assert "2 runs, 1 diverged, 1 ok" in r.stdout
    by = {r["platens.1.velocity"]: r for r in rows(tmp_path / "out").values()}
    ok, bad = by["[0.0, -0.01]"], by["[0.0, -300.0]"]
    assert ok["status"] == "ok" and ok["error"] is None and ok["steps"] == 1500
    assert bad["status"] == "diverged" and "stable step" in bad["error"] and 0 < bad["steps"] < 1500
    m = json.loads((tmp_path / "out" / "runs" / bad["run_id"] / "manifest.json").read_text())
    assert m["status"] == "diverged" and m["steps"] == bad["steps"]
    assert gl.Campaign.load(s).run(tmp_path / "out", client=two, plot=False, log=lambda m: None).todo == []


def test_a_campaign_run_is_bitwise_the_same_scenario_run_alone(two, tmp_path):
    # Two runs of the campaign against grainlink run of the same scenario
    # (the run's TOML written beside the base, so relative paths agree):
    # the same series, events and final state to the byte, and the same
    # summary but for its wall time.
    base(tmp_path, steps=4000)
    s = spec(tmp_path, '[grid]\n"sample.defect" = [18, 19]\n"friction.default" = [0.2]\n')
    c = gl.Campaign.load(s)
    out = tmp_path / "out"
    c.run(out, client=two, plot=False, threads_per_run=2, log=lambda m: None)
    for k, r in enumerate(c.runs):
        alone = tmp_path / f"alone{k}"
        (tmp_path / f"run{k}.toml").write_text(tomli_w.dumps(r.raw))
        if k == 0:
            p = cli("run", tmp_path / f"run{k}.toml", "--out", alone, "--quiet")
            assert p.returncode == 0, p.stderr
        else:  # what grainlink run calls, in this process (a second CLI start-up is 2 s)
            gl.Scenario.load(tmp_path / f"run{k}.toml").run(out=alone)
        mine = out / "runs" / r.run_id
        assert sorted(os.listdir(mine)) == sorted(os.listdir(alone)), "the same files as grainlink run"
        for name in ("series.csv", "events.csv", "state.json"):
            assert (mine / name).read_bytes() == (alone / name).read_bytes(), name
        a, b = (json.loads((d / "summary.json").read_text()) for d in (mine, alone))
        assert a.pop("wall_time_s") > 0 and b.pop("wall_time_s") > 0 and a == b
        assert json.loads((mine / "manifest.json").read_text())["scenario_digest"] == \
            json.loads((alone / "manifest.json").read_text())["scenario_digest"]


def test_the_example_campaign_runs_at_a_small_size(two, tmp_path):
    # The example's grid (5 samples × 2 platen frictions) on its base scenario
    # stopped after 1000 steps: every run ok, the defects named in the table.
    ex = (ROOT / "examples" / "campaigns" / "delenne2002_defects.toml").read_text()
    (tmp_path / "campaigns").mkdir()
    (tmp_path / "campaigns" / "ex.toml").write_text(ex)
    dispersed = base(tmp_path, steps=1000, name="delenne2002_dispersed.toml")
    dispersed.write_text(dispersed.read_text() + '\n[dispersion]\nstrength = { distribution = "weibull", modulus = 5.0 }\n')
    c = gl.Campaign.load(tmp_path / "campaigns" / "ex.toml")
    assert len(c.runs) == 25  # 5 samples x 5 seeds
    c.run(tmp_path / "out", client=two, plot=False, log=lambda m: None)
    got = list(rows(tmp_path / "out").values())
    assert len(got) == 25 and all(r["status"] == "ok" for r in got)
    # The bonds of each sample: 77 intact (MODEL.md §7), fewer with a disc removed.
    bonds = {r["sample.defect"]: r["bonds"] for r in got}
    assert bonds["[]"] == 77 and all(bonds[str(d)] < 77 for d in (12, 13, 18, 19))
    # Five specimens of each: seeds 0..4, five different scenarios (their bonds' strengths).
    for d in ("[]", "12", "13", "18", "19"):
        group = [r for r in got if r["sample.defect"] == d]
        assert sorted(r["seed"] for r in group) == [0, 1, 2, 3, 4] and len({r["run_id"] for r in group}) == 5


def test_a_campaign_over_a_material_test_varies_the_material_and_the_test(two, tmp_path):
    # [campaign] test/sample: ucs on a 10 x 8 lattice (a folder as grainlink
    # sample writes it), the grid over a bond strength and the platens'
    # friction. Each run writes what grainlink test writes, and its row holds
    # the summary's scalars; a run is bitwise the test run alone by the API
    # with the same material and settings (the independent path).
    from grainlink import laws, samples
    from grainlink.io import write_csv
    from grainlink.material_outputs import write_test
    from grainlink.materials import BondMaterial

    lattice = samples.hexagonal_lattice(10, 8)
    folder = tmp_path / "samples" / "lattice"
    folder.mkdir(parents=True)
    write_csv(folder / "grains.csv", ["id", "x_m", "y_m", "radius_m"],
              ((int(i), float(x), float(y), float(r)) for i, (x, y), r in zip(lattice.ids, lattice.positions, lattice.radii)))
    write_csv(folder / "bonds.csv", ["id", "grain_i", "grain_j"], (tuple(int(v) for v in b) for b in lattice.bonds))
    s = tmp_path / "c.toml"
    s.write_text('[campaign]\ntest = "ucs"\nsample = "samples/lattice"\n[grid]\n'
                 '"criterion.tensile_strength" = [1000.0, 1500.0]\n"test.platen_friction" = [0.0, 0.3]\n')
    c = gl.Campaign.load(s)
    out = tmp_path / "out"
    c.run(out, client=two, plot=False, log=lambda m: None)
    got = rows(out)
    assert len(got) == 4 and all(r["status"] == "ok" for r in got.values()), got
    for r in c.runs:
        mine = out / "runs" / r.run_id
        assert {"curve.csv", "summary.json", "events.csv", "curve.png", "fracture.png", "manifest.json"} <= set(os.listdir(mine))
        summary = json.loads((mine / "summary.json").read_text())
        row = got[r.run_id]
        assert row["peak_stress_Pa"] == summary["peak_stress_Pa"] and row["cracks.total"] == summary["cracks"]["total"]
        assert row["settings.platen_friction"] == r.values["test.platen_friction"]
        assert row["settings.criterion.tensile_strength"] == r.values["criterion.tensile_strength"]
    r = c.runs[1]
    alone = gl.tests.ucs(lattice, BondMaterial(criterion=laws.Paraboloid(tensile_strength=r.values["criterion.tensile_strength"])),
                         gl.tests.TestSettings(platen_friction=r.values["test.platen_friction"]))
    write_test(alone, tmp_path / "alone")
    for name in ("curve.csv", "events.csv"):
        assert (out / "runs" / r.run_id / name).read_bytes() == (tmp_path / "alone" / name).read_bytes(), name


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_and_a_worker_started_by_hand_run_a_campaign_by_address(by_hand, tmp_path):
    from distributed import Client

    base(tmp_path)
    s = spec(tmp_path, '[grid]\n"sample.defect" = [12, 13, 18]\n')
    r = cli("campaign", s, "--out", tmp_path / "out", "--scheduler", by_hand, "--quiet")
    assert r.returncode == 0, r.stderr
    got = rows(tmp_path / "out")
    assert len(got) == 3 and all(x["status"] == "ok" for x in got.values())
    with Client(by_hand, timeout="30s") as c:
        workers = set(c.scheduler_info()["workers"])
    assert len(workers) == 1 and {x["worker"] for x in got.values()} == workers, "run by the worker started by hand"


def _long(tmp_path: Path) -> Path:
    """Runs of about half a second each: no ruin stop, 30 000 steps."""
    return base(tmp_path, stop="[stop]\nmax_steps = 30000\n")


def test_ctrl_c_leaves_a_consistent_table_and_the_campaign_goes_on(two, tmp_path):
    _long(tmp_path)
    s = spec(tmp_path, 'replicates = 6\n')
    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "grainlink.cli", "campaign", s, "--out", out, "--workers", "2", "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not (out / "runs.parquet").is_file() and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)  # as a terminal does: the campaign and its workers
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    done = rows(out)
    assert 1 <= len(done) < 6 and all(r["status"] == "ok" for r in done.values())
    for i in done:
        assert json.loads((out / "runs" / i / "manifest.json").read_text())["status"] == "finished"
    # A run the workers finished after the table was written is whole too
    # (written beside, renamed): the campaign reads its row back, not running it again.
    visible = [e for e in os.listdir(out / "runs") if not e.startswith(".")]
    assert set(done) <= set(visible)
    for e in visible:
        assert json.loads((out / "runs" / e / "manifest.json").read_text())["status"] == "finished"
    st = gl.Campaign.load(s).run(out, client=two, plot=False, log=lambda m: None)
    assert len(st.todo) == 6 - len(visible)
    after = rows(out)
    assert len(after) == 6 and {i: after[i] for i in done} == done


def test_a_worker_killed_mid_run_loses_nothing_and_its_run_is_run_again(two, tmp_path):
    # Four runs of about half a second on two workers; the worker running one is
    # killed (SIGKILL) once its part folder shows: Dask reruns that run on
    # the other worker or the restarted one; every run ends ok and whole.
    _long(tmp_path)
    s = spec(tmp_path, 'replicates = 4\n')
    out = tmp_path / "out"
    box = {}
    t = threading.Thread(target=lambda: box.update(st=gl.Campaign.load(s).run(out, client=two, plot=False, log=lambda m: None)))
    t.start()
    deadline, killed = time.monotonic() + 120, None
    while killed is None and time.monotonic() < deadline:
        parts = [e for e in os.listdir(out / "runs") if ".part-" in e] if (out / "runs").is_dir() else []
        if parts:
            killed = (parts[0][1:17], int(parts[0].split(".part-")[1].split("-")[0]))
            before = {e: (out / "runs" / e / "state.json").stat().st_mtime_ns for e in os.listdir(out / "runs")
                      if not e.startswith(".")}
            os.kill(killed[1], signal.SIGKILL)
        time.sleep(0.02)
    t.join(timeout=180)
    assert killed is not None and not t.is_alive()
    got = rows(out)
    assert len(got) == 4 and all(r["status"] == "ok" for r in got.values()), got
    assert got[killed[0]]["steps"] == 30000 and got[killed[0]]["worker"] is not None
    for i in got:
        assert json.loads((out / "runs" / i / "manifest.json").read_text())["status"] == "finished"
    assert sorted(os.listdir(out / "runs")) == sorted(got), "no part folder left"
    assert all((out / "runs" / e / "state.json").stat().st_mtime_ns == m for e, m in before.items()), \
        "the runs finished before the kill were not run again"
