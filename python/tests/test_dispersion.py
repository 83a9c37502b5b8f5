"""Heterogeneous bonds (issue #17): per-bond strength (and stiffness) factors
drawn from a Weibull or truncated normal distribution of mean 1 (grainlink.dispersion,
docs/material-tests.md, Bond dispersion), read from and written to the bonds CSV, seeded by
scenario.seed; uniform bonds stay the engine's bits."""

import json
import math
import re

import numpy as np
import pytest
from scipy import stats
from typer.testing import CliRunner

import grainlink as gl
from grainlink import dispersion
from grainlink.io import write_csv
from grainlink.sample import Sample
from grainlink.cli import app
from grainlink.compression import CompressionSettings, compress
from grainlink.scenario import Scenario

RUNNER = CliRunner()


def law(**kw):
    return dispersion.Distribution(**kw)


def test_weibull_factors_have_mean_one_and_the_modulus():
    """20 000 draws of modulus m = 5: the mean is 1 (by the scale 1/Γ(1 + 1/m))
    within 1% (six standard errors: cv ≈ 0.23, 0.23/√20000 = 0.16%); the
    modulus fitted by maximum likelihood (scipy.stats.weibull_min, location 0)
    is 5 within 3% (its standard error is about 0.78 m/√N = 0.6%)."""
    k = dispersion.draw_factors(law(distribution="weibull", modulus=5.0), 20_000, seed=4)
    assert abs(k.mean() - 1.0) < 0.01
    m, loc, scale = stats.weibull_min.fit(k, floc=0.0)
    assert abs(m - 5.0) < 0.03 * 5.0, m
    assert abs(scale - 1.0 / math.gamma(1.2)) < 0.01, scale
    # The Weibull cv of modulus m, sqrt(Γ(1 + 2/m)/Γ(1 + 1/m)² − 1), 0.229 for m = 5.
    cv = math.sqrt(math.gamma(1.4) / math.gamma(1.2) ** 2 - 1)
    assert abs(k.std() - cv) < 0.03 * cv


def test_normal_factors_have_mean_one_and_the_cv_and_are_positive():
    """cv = 0.2: truncation at 0 is five standard deviations away (3e-7 of
    the draws), so mean 1 within 1% and std 0.2 within 3% (standard errors
    0.14% and 0.5% for 20 000 draws); cv = 1 keeps every factor > 0."""
    k = dispersion.draw_factors(law(distribution="normal", cv=0.2), 20_000, seed=4)
    assert abs(k.mean() - 1.0) < 0.01 and abs(k.std() - 0.2) < 0.03 * 0.2
    wide = dispersion.draw_factors(law(distribution="normal", cv=1.0), 5_000, seed=4)
    assert (wide > 0).all() and np.isfinite(wide).all()


def scenario_text(extra="", seed=3, sample="[sample]\ngenerator = 'delenne2002'\n"):
    return f"[scenario]\nseed = {seed}\n{sample}{extra}"


DISPERSED = "[dispersion]\nstrength = { distribution = 'weibull', modulus = 4.0 }\n"
BOTH = DISPERSED + "stiffness = { distribution = 'normal', cv = 0.1 }\n"


def test_factors_are_drawn_from_the_seed_in_bond_id_order(tmp_path):
    """The same seed gives the same factors to the bit, another seed others;
    the engine holds them by bond id (as the sample's rows give them)."""
    a = Scenario.from_dict(_toml(scenario_text(DISPERSED)))
    b = Scenario.from_dict(_toml(scenario_text(DISPERSED)))
    c = Scenario.from_dict(_toml(scenario_text(DISPERSED, seed=4)))
    ka = a.sample.strength_factors
    assert ka is not None and len(ka) == len(a.sample.bonds) == 77
    assert ka.tobytes() == b.sample.strength_factors.tobytes()
    assert not np.array_equal(ka, c.sample.strength_factors)
    order = np.argsort(a.sample.bonds[:, 0])
    sim = a.simulation()
    assert np.array_equal(sim.bond_strength_factors, ka[order])
    # Uniform: no factors anywhere, the engine's ones.
    u = Scenario.from_dict(_toml(scenario_text()))
    assert u.sample.strength_factors is None and "dispersion" not in u.resolved()
    assert (u.simulation().bond_strength_factors == 1.0).all()


def test_stiffness_factors_are_drawn_on_their_own_stream_and_set_the_time_step():
    """[dispersion] stiffness draws from (seed, 2), not the strengths' (seed,
    1); the engine holds them by bond id; the stiffest bond (c > 1) lowers the
    stable step: dt ≤ the uniform sample's (the bound is linear in each
    bond's stiffness, tests/strength_factors.rs checks dt ∝ 1/sqrt(c))."""
    sc = Scenario.from_dict(_toml(scenario_text(BOTH)))
    k, c = sc.sample.strength_factors, sc.sample.stiffness_factors
    assert c is not None and not np.array_equal(k, c) and c.max() > 1.0
    assert abs(c.mean() - 1.0) < 5 * 0.1 / np.sqrt(len(c))  # five standard errors of a mean of 77 draws of cv 0.1
    sim = sc.simulation()
    assert np.array_equal(sim.bond_stiffness_factors, c[np.argsort(sc.sample.bonds[:, 0])])
    assert sim.dt < Scenario.from_dict(_toml(scenario_text())).simulation().dt


def _toml(text):
    import tomllib

    return tomllib.loads(text)


def _write_file_sample(tmp_path, sample, with_factors):
    write_csv(tmp_path / "grains.csv", ["id", "x_m", "y_m", "radius_m"],
                    [[int(i), float(x), float(y), float(r)] for i, (x, y), r in zip(sample.ids, sample.positions, sample.radii)])
    if not with_factors:
        sample = Sample(sample.positions, sample.radii, sample.ids, sample.bonds)
    dispersion.write_bonds_csv(tmp_path / "bonds.csv", sample)
    return "[sample]\ngenerator = 'file'\ngrains = 'grains.csv'\nbonds = 'bonds.csv'\n"


def test_the_bonds_csv_round_trips_the_factors(tmp_path):
    """Written with repr precision and read back by the file generator: the
    same factors to the bit, and a scenario that also has [dispersion] is
    refused (one source of factors)."""
    drawn = Scenario.from_dict(_toml(scenario_text(BOTH))).sample
    text = _write_file_sample(tmp_path, drawn, True)
    assert (tmp_path / "bonds.csv").read_text().splitlines()[0] == "id,grain_i,grain_j,strength_factor,stiffness_factor"
    back = Scenario.from_dict(_toml(text), base=tmp_path).sample
    assert back.strength_factors.tobytes() == drawn.strength_factors.tobytes()
    assert back.stiffness_factors.tobytes() == drawn.stiffness_factors.tobytes()
    with pytest.raises(gl.InputError, match=r"dispersion\.strength: the bonds file gives a strength_factor column"):
        Scenario.from_dict(_toml(text + DISPERSED), base=tmp_path)


def _bits(sim):
    return (sim.positions.tobytes(), sim.velocities.tobytes(), sim.angles.tobytes(), [e.step for e in sim.events])


def test_factors_of_one_give_the_uniform_bits_and_uniform_state_files_are_unchanged(tmp_path):
    """A bonds CSV whose factors (strength and stiffness) are all exactly 1.0
    runs the engine's scaled path (loads × 1/1 and × 1, the time step from
    stiffnesses × 1) and gives the bits of the same sample without the
    column, through the first ruptures of a compression (MODEL.md §7); the
    uniform run's restart state has no factor key (so its digest is the one
    grainlink wrote before factors existed: the lattice bench digest
    b88119b9ba83d972 is unchanged too, bench/journal.md)."""
    paper = gl.samples.delenne2002()
    runs = []
    for ones in (False, True):
        folder = tmp_path / str(ones)
        folder.mkdir()
        s = paper if not ones else Sample(paper.positions, paper.radii, paper.ids, paper.bonds,
                                          strength_factors=np.ones(len(paper.bonds)), stiffness_factors=np.ones(len(paper.bonds)))
        text = _write_file_sample(folder, s, ones)
        sc = Scenario.from_dict(_toml(text + "[[platens]]\nside = 'bottom'\n[[platens]]\nside = 'top'\nvelocity = [0.0, -0.05]\n"),
                                base=folder)
        sim = sc.simulation()
        sim.run(30_000)
        runs.append(sim)
    assert runs[0].broken_bonds > 0, "bonds broke"
    assert _bits(runs[0]) == _bits(runs[1])
    assert runs[0].dt == runs[1].dt
    assert "strength_factor" not in runs[0].save_state() and "stiffness_factor" not in runs[0].save_state()
    assert "strength_factor" in runs[1].save_state() and "stiffness_factor" in runs[1].save_state()


BAD = [
    ("unknown distribution", "strength = { distribution = 'gamma', modulus = 3.0 }", r"dispersion\.strength\.distribution: got 'gamma'"),
    ("negative modulus", "strength = { distribution = 'weibull', modulus = -3.0 }", r"dispersion\.strength\.modulus: got -3\.0"),
    ("nan modulus", "strength = { distribution = 'weibull', modulus = nan }", r"dispersion\.strength\.modulus: got nan"),
    ("cv beyond 1", "strength = { distribution = 'normal', cv = 1.5 }", r"dispersion\.strength\.cv: got 1\.5"),
    ("cv zero", "strength = { distribution = 'normal', cv = 0.0 }", r"dispersion\.strength\.cv: got 0\.0"),
    ("weibull without modulus", "strength = { distribution = 'weibull' }", r"dispersion\.strength.*needs modulus"),
    ("normal given a modulus", "strength = { distribution = 'normal', cv = 0.1, modulus = 3.0 }", r"modulus is not a parameter"),
    ("unknown key", "strength = { distribution = 'normal', cv = 0.1 }\nstifness = 3", r"dispersion\.stifness"),
    ("empty table", "", r"give strength, stiffness or both"),
    ("stiffness with the softening law", "stiffness = { distribution = 'normal', cv = 0.1 }\n[bond_law]\ntype = 'linear_softening'",
     r"dispersion\.stiffness: bond_law is 'linear_softening', expected 'linear_elastic_brittle'"),
]


@pytest.mark.parametrize("table, pattern", [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_bad_dispersion_keys_exit_2_naming_the_key(table, pattern, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(scenario_text("[dispersion]\n" + table + "\n"))
    for args in (["check", str(p)], ["run", str(p), "--out", str(tmp_path / "out"), "--quiet"]):
        r = RUNNER.invoke(app, args)
        assert r.exit_code == 2, (r.output, r.exception)
        assert re.search(pattern, r.output), r.output
        assert "Traceback" not in r.output
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("column", ["strength_factor", "stiffness_factor"])
@pytest.mark.parametrize("value, says", [("0.0", "factor > 0"), ("-1", "factor > 0"),
                                         ("inf", "expected a finite number"), ("x", "expected a number")])
def test_a_bad_factor_in_the_bonds_csv_exits_2_naming_file_line_and_column(column, value, says, tmp_path):
    (tmp_path / "grains.csv").write_text("id,x_m,y_m,radius_m\n1,0,0,0.004\n2,0.008,0,0.004\n")
    (tmp_path / "bonds.csv").write_text(f"id,grain_i,grain_j,{column}\n1,1,2,{value}\n")
    p = tmp_path / "s.toml"
    p.write_text("[sample]\ngenerator = 'file'\ngrains = 'grains.csv'\nbonds = 'bonds.csv'\n[stop]\nmax_steps = 10\n")
    r = RUNNER.invoke(app, ["check", str(p)])
    assert r.exit_code == 2 and re.search(rf"bonds\.csv line 2, column {column}: got .*{re.escape(says)}", r.output), r.output


def bond_cv(modulus):
    """cv of a Weibull distribution of modulus m: sqrt(Γ(1 + 2/m)/Γ(1 + 1/m)² − 1)."""
    return math.sqrt(math.gamma(1 + 2 / modulus) / math.gamma(1 + 1 / modulus) ** 2 - 1)


def compressions(modulus, seeds):
    """Peak platen force and force at the first rupture (N) of a 10 × 10
    bonded hexagonal lattice of the paper's discs compressed between platens
    until ruin (grainlink.compression, the paper's settings), its bonds'
    strengths × Weibull factors of this modulus (None: uniform), per seed.
    Lubricated platens (μ 0, the material tests' default): with μ 0.3 the
    platens hold the grains and the first rupture happens where their
    restraint concentrates the load, so its force's cv falls 35% below the
    bonds' at m = 10 (0.078 against 0.120) — a weakest link among unequal
    shares of the load, not the bonds' own scatter."""
    lattice = gl.samples.hexagonal_lattice(10, 10)
    out = []
    for seed in seeds:
        k = None if modulus is None else dispersion.draw_factors(law(distribution="weibull", modulus=modulus), len(lattice.bonds), seed)
        s = compress(Sample(lattice.positions, lattice.radii, lattice.ids, lattice.bonds, strength_factors=k), CompressionSettings(platen_friction=0.0)).summary
        out.append((s["peak_force_N"], s["force_at_first_rupture_N"]))
    return np.array(out).T


def test_the_scatter_of_the_peak_force_grows_as_the_weibull_modulus_falls():
    """20 specimens (seeds) of a bonded lattice in platen compression for
    each of two Weibull moduli:

    - the coefficient of variation of the peak force is larger for m = 3
      (bond strength cv 0.36) than for m = 10 (cv 0.12), the issue's
      expectation (measured: 0.073 and 0.038, each known to about 16% with 20
      specimens, sqrt(1/(2·20)));
    - the mean peak falls with the modulus, below the uniform lattice's
      (more weak bonds; measured 0.69 and 0.84 of it);
    - the force at the first rupture is a weakest-link strength: the minimum
      of Weibull strengths of modulus m is Weibull of modulus m, so its cv is
      the bonds' within 30% (20 specimens' 16%, and the bonds' unequal shares
      of the load; measured −15% at both moduli)."""
    seeds = range(20)
    (uniform,), _ = compressions(None, [0])
    cv = lambda f: f.std() / f.mean()  # noqa: E731
    (p3, r3), (p10, r10) = compressions(3.0, seeds), compressions(10.0, seeds)
    assert cv(p3) > cv(p10), (cv(p3), cv(p10))
    assert p3.mean() < p10.mean() < uniform, (p3.mean(), p10.mean(), uniform)
    for m, first in ((3.0, r3), (10.0, r10)):
        assert abs(cv(first) / bond_cv(m) - 1) < 0.3, (m, cv(first), bond_cv(m))
