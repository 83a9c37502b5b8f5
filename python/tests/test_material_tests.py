"""The material tests (grainlink.material_tests, `grainlink test`) on regular
bonded hexagonal lattices (no randomness): each test states what it expects,
its tolerance and where the expected value comes from."""

import csv
import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

import grainlink as gl
from grainlink import laws, samples
from grainlink.analysis import static_response
from grainlink.cli import app
from grainlink.io import write_csv
from grainlink.material_tests import Geometry, edge_grains, lateral_strain_of, mohr_coulomb
from grainlink.materials import BondMaterial

RUNNER = CliRunner()

#: The paper's bonds (MODEL.md §3-4) with strengths a quarter of the
#: paper's: the elastic comparison is with a small-displacement solve, and at
#: the paper's strengths the UCS of this lattice peaks at 0.8% axial (1.4%
#: lateral) strain, where the lattice's change of shape already lowers the
#: tangent at 50% of the peak by 2.5% (measured; 0.9% at a quarter, 0.5% at a
#: tenth). The stiffnesses, which the static solve checks, are the paper's.
WEAK = BondMaterial(criterion=laws.Paraboloid(tensile_strength=375.0, shear_strength=225.0, moment_strength=0.725))


@pytest.fixture(scope="module")
def lattice():
    return samples.hexagonal_lattice(10, 8)


def test_ucs_elastic_constants_agree_with_a_static_solve_of_the_lattice(lattice):
    """Frictionless platens: the DEM's stiffness_N_per_m (slope of platen
    force against travel), youngs_modulus_Pa (tangent at 50% of the peak)
    and poisson_ratio agree within 2% with the linear static solve of the
    same bond network (analysis.static_response: no time integration; the
    traction or compression Ψ_n of each bond chosen by the sign of its d_n,
    iterated; the platens' penalty springs of the contact law), E = k H/(W L)
    and ν = −ε_lat/ε_ax from the solve's displacement field, the lateral
    strain measured on the same edge grains."""
    r = gl.tests.ucs(lattice, WEAK)
    s = r.summary
    g = Geometry.of(lattice, WEAK.length)
    static = static_response(lattice, WEAK.bond_law, platen_stiffness=laws.CundallStrack().normal_stiffness)
    k = static["stiffness_N_per_m"]
    left, right = edge_grains(lattice)
    lateral_per_travel = -lateral_strain_of(static["displacement"][:, 0], left, right, g.width)
    assert s["settings"]["platen_friction"] == 0.0
    assert s["stiffness_N_per_m"] == pytest.approx(k, rel=0.02)
    assert s["youngs_modulus_Pa"] == pytest.approx(k * g.height / (g.width * g.length), rel=0.02)
    assert s["poisson_ratio"] == pytest.approx(-lateral_per_travel * g.height, rel=0.02)
    # Quasi-static by the default rate: the inertial number is small.
    assert s["inertial_number"] < 1e-3
    assert s["cracks"]["total"] == sum(s["cracks"][m] for m in ("traction", "shear", "moment")) > 0


def test_brazilian_first_cracks_open_in_traction_near_the_loaded_diameter():
    """A disc between platens splits along the loaded (vertical) diameter,
    where the horizontal stress is tensile (Hondros 1959): the first three
    cracks are in traction (the normal term of the criterion dominates) and
    lie within a tenth of the diameter of it. The strength is σ_t = 2F/(πDL)."""
    disc = samples.hexagonal_lattice(17, 15, shape="disc")
    r = gl.tests.brazilian(disc)
    g = Geometry.of(disc, BondMaterial().length)
    centre_x = 0.5 * (g.xmin + g.xmax)
    first = r.events[:3]
    assert len(first) == 3
    assert r.modes[:3] == ["traction"] * 3
    for e in first:
        assert abs(e.position[0] - centre_x) <= 0.1 * g.height
    s = r.summary
    assert s["tensile_strength_Pa"] == pytest.approx(2 * s["peak_force_N"] / (math.pi * g.height * g.length), rel=1e-12)


def lattice_tensile_strength(cols: int, material: BondMaterial, length: float) -> float:
    """The analytic strength (Pa) of a hexagonal lattice (rows horizontal,
    discs of radius r, width W = (2 cols + 1) r) pulled vertically: the uniform
    (affine) state with zero lateral stress and no rotation, every bond of
    direction θ stretched by d(c² ε_xx + s² ε_yy) and slid by d c s (ε_yy − ε_xx).
    Zero σ_xx gives ε_xx/ε_yy = −3(Ψ_t − Ψ_s)/(8Ψ_c + Ψ_t + 3Ψ_s) (the
    horizontal bonds compressed, Ψ_c; the inclined ones in traction, Ψ_t).
    The inclined bonds break when the paraboloid's ζ reaches 0 (MODEL.md Eq. 5:
    f_n/f_n^r + (f_t/f_t^r)² = 1, no moment without rotation); each then
    carries f_n sin 60° + f_t cos 60° across a horizontal plane, which
    2 cols − 1 of them cross."""
    b, c = material.bond_law, material.criterion
    kt, kc, ks = b.tensile_stiffness, b.compressive_stiffness, b.shear_stiffness
    a = -3 * (kt - ks) / (8 * kc + kt + 3 * ks)
    cos, sin = 0.5, math.sqrt(3) / 2
    ratio = (ks * cos * sin * (1 - a)) / (kt * (cos**2 * a + sin**2))  # f_t / f_n
    # f_n/T + (ratio f_n / S)² = 1
    A, B = (ratio / c.shear_strength) ** 2, 1 / c.tensile_strength
    fn = (-B + math.sqrt(B * B + 4 * A)) / (2 * A)
    per_bond = fn * sin + ratio * fn * cos
    width = (2 * cols + 1) * material.radius  # odd rows shifted by one radius
    return (2 * cols - 1) * per_bond / (width * length)


def test_tension_strength_of_a_lattice_is_the_analytic_one():
    """Direct tension of a 12 × 8 lattice: the strength agrees within 5% with
    lattice_tensile_strength (the bond strengths and the 15 bonds crossing
    the failure plane)."""
    cols = 8
    lat = samples.hexagonal_lattice(12, cols)
    material = BondMaterial()
    r = gl.tests.tension(lat, material)
    expected = lattice_tensile_strength(cols, material, material.length)
    assert r.summary["tensile_strength_Pa"] == pytest.approx(expected, rel=0.05)
    assert r.modes[0] == "traction"


def test_biaxial_holds_the_lateral_stress_and_strength_grows_with_confinement(lattice):
    """The servo-controlled side walls hold the lateral stress within 2% of
    its target from 10% of the peak deviator until the first crack (the
    bursts of cracks at the peak move it by up to about 2% for a chunk,
    docs/material-tests.md); the peak deviator grows with confinement,
    so the Mohr–Coulomb fit has a positive friction angle; the fit goes
    through the two peaks exactly (two points, one line)."""
    r = gl.tests.biaxial(lattice, confining=(1e6, 3e6))
    peaks = []
    for c in r.confinements:
        cu, s = c.curve, c.summary
        q = cu["axial_stress_Pa"] - cu["lateral_stress_Pa"]
        ip = int(np.argmax(q))
        cracks = cu["cracks_traction"] + cu["cracks_shear"] + cu["cracks_moment"]
        first = int(np.argmax(cracks > 0)) if cracks[-1] > 0 else len(q)
        held = (np.arange(len(q)) < min(first, ip + 1)) & (q >= 0.1 * q[ip])
        assert held.sum() > 50
        assert np.max(np.abs(cu["lateral_stress_Pa"][held] / s["confining_stress_Pa"] - 1)) < 0.02
        peaks.append(s["peak_deviator_Pa"])
    assert peaks[1] > peaks[0]
    fit = r.summary
    assert fit["friction_angle_deg"] > 0
    phi = math.radians(fit["friction_angle_deg"])
    for p in fit["peaks"]:
        s1 = p["lateral_stress_Pa"] * (1 + math.sin(phi)) / (1 - math.sin(phi)) + 2 * fit["cohesion_Pa"] * math.cos(phi) / (1 - math.sin(phi))
        assert s1 == pytest.approx(p["axial_stress_Pa"], rel=1e-9)


def test_mohr_coulomb_fit_recovers_a_known_envelope():
    """Peaks made on the line σ1 = σ3 (1 + sin φ)/(1 − sin φ) + 2c cos φ/(1 − sin φ)
    for c = 2 MPa, φ = 30° give back c and φ."""
    phi, c = math.radians(30.0), 2e6
    s3 = np.array([0.0, 1e6, 4e6])
    s1 = s3 * (1 + math.sin(phi)) / (1 - math.sin(phi)) + 2 * c * math.cos(phi) / (1 - math.sin(phi))
    fit = mohr_coulomb(s3, s1)
    assert fit["cohesion_Pa"] == pytest.approx(c, rel=1e-9)
    assert fit["friction_angle_deg"] == pytest.approx(30.0, rel=1e-9)
    assert mohr_coulomb([1e6], [5e6]) == {"cohesion_Pa": None, "friction_angle_deg": None}


def write_sample_folder(sample, folder):
    folder.mkdir()
    write_csv(folder / "grains.csv", ["id", "x_m", "y_m", "radius_m"],
              ((int(i), float(x), float(y), float(r)) for i, (x, y), r in zip(sample.ids, sample.positions, sample.radii)))
    write_csv(folder / "bonds.csv", ["id", "grain_i", "grain_j"], (tuple(int(v) for v in b) for b in sample.bonds))
    return folder


def test_cli_writes_the_curve_summary_events_and_plots(tmp_path):
    """`grainlink test ucs --sample FOLDER` writes every output; the summary
    is what the curve says; curve.csv has the issue's columns; --check-rate
    reports the half-rate strength within 2% (the loading rule's claim)."""
    folder = write_sample_folder(samples.hexagonal_lattice(8, 6), tmp_path / "sample")
    out = tmp_path / "out"
    r = RUNNER.invoke(app, ["test", "ucs", "--sample", str(folder), "--out", str(out), "--check-rate"])
    assert r.exit_code == 0, r.output
    for name in ("curve.csv", "summary.json", "events.csv", "curve.png", "fracture.png"):
        assert (out / name).is_file()
    with open(out / "curve.csv") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    for col in ("axial_strain", "axial_stress_Pa", "lateral_strain", "volumetric_strain", "platen_displacement_m",
                "platen_force_N", "cracks_traction", "cracks_shear", "cracks_moment"):
        assert col in header
    data = np.array(rows[1:], dtype=float)
    s = json.loads((out / "summary.json").read_text())
    assert s["peak_stress_Pa"] == pytest.approx(data[:, header.index("axial_stress_Pa")].max(), rel=1e-12)
    assert s["cracks"]["total"] == len((out / "events.csv").read_text().splitlines()) - 1
    assert s["rate_check"]["within_2_percent"] is True


def test_cli_reads_a_sample_toml_and_runs_biaxial_into_subfolders(tmp_path):
    toml = tmp_path / "sample.toml"
    toml.write_text('[sample]\ngenerator = "triangular_rows"\nrows = [6, 5, 6, 5, 6, 5, 6, 5]\nradius = 0.004\n')
    out = tmp_path / "out"
    r = RUNNER.invoke(app, ["test", "biaxial", "--sample", str(toml), "--out", str(out), "--confining", "1e6", "--confining", "2e6"])
    assert r.exit_code == 0, r.output
    assert (out / "summary.json").is_file()
    for sub in ("confining_1000000Pa", "confining_2000000Pa"):
        assert (out / sub / "curve.csv").is_file() and (out / sub / "summary.json").is_file()
    s = json.loads((out / "summary.json").read_text())
    assert s["cohesion_Pa"] is not None and s["friction_angle_deg"] is not None


@pytest.mark.parametrize("args, pattern", [
    (["ucs", "--strain-rate", "-1"], "--strain-rate"),
    (["ucs", "--platen-friction", "nan"], "--platen-friction"),
    (["biaxial", "--confining", "-5"], "--confining"),
    (["ucs", "--confining", "1e6"], "only the biaxial"),
    (["brazilian"], "disc-shaped"),
    (["ucs", "--sample-missing"], "No such option"),
])
def test_bad_input_exits_2_writing_nothing(args, pattern, tmp_path):
    toml = tmp_path / "sample.toml"
    # A 12 × 12 rectangle: no disc (its corners reach 0.2 D beyond the circle).
    toml.write_text('[sample]\ngenerator = "triangular_rows"\nrows = [12, 11, 12, 11, 12, 11, 12, 11, 12, 11, 12, 11, 12, 11]\nradius = 0.004\n')
    out = tmp_path / "out"
    extra = [] if "--sample-missing" in args else ["--sample", str(toml)]
    r = RUNNER.invoke(app, ["test", *args, *extra, "--out", str(out)])
    assert r.exit_code == 2
    assert pattern in r.output
    assert not out.exists()


@pytest.mark.parametrize("make, pattern", [
    (lambda p: p.mkdir(), "no grains.csv"),
    (lambda p: p.write_text("[scenario]\nseed = 1\n"), "no \\[sample\\] table"),
    (lambda p: p.write_text("[sample]\ngenerator = 'nope'\n"), "sample.generator"),
    (lambda p: p.write_text("[sample\n"), "invalid sample file"),
])
def test_a_bad_sample_is_refused_naming_it(make, pattern, tmp_path):
    p = tmp_path / "s"
    make(p)
    out = tmp_path / "out"
    r = RUNNER.invoke(app, ["test", "ucs", "--sample", str(p), "--out", str(out)])
    assert r.exit_code == 2
    import re

    assert re.search(pattern, r.output), r.output
    assert not out.exists()


def test_set_platen_target_moves_a_force_controlled_platen_and_refuses_a_velocity_one(lattice):
    """Simulation.set_platen_target changes a servo's target force (N): a
    side wall with a target the sample does not push back with moves in (its
    normal force rises towards the target); a velocity-controlled platen, a
    platen index out of range and a NaN are refused with InputError."""
    from grainlink.sample import Platen
    from grainlink.simulation import Simulation

    g = Geometry.of(lattice, 0.06)
    control = {"type": "force", "target": 0.0, "gain": 2e-4, "max_speed": 0.05}
    walls = [Platen(point=(g.xmin, 0.0), normal=(1.0, 0.0), control=dict(control)),
             Platen(point=(g.xmax, 0.0), normal=(-1.0, 0.0), control=dict(control)),
             Platen(point=(0.0, g.ymin), normal=(0.0, 1.0))]
    sim = Simulation(lattice, platens=walls, local_damping=0.7)
    sim.run(200)
    assert abs(sim.platen_normal_forces[0]) < 1e-9  # target 0: the wall stays off
    sim.set_platen_target(0, 1000.0)
    sim.set_platen_target(1, 1000.0)
    sim.run(3000)
    assert sim.platen_displacements[0, 0] > 0 and sim.platen_displacements[1, 0] < 0
    assert sim.platen_normal_forces[0] == pytest.approx(1000.0, rel=0.05)
    for bad in ((2, 1.0), (7, 1.0), (0, float("nan"))):
        with pytest.raises(gl.InputError):
            sim.set_platen_target(*bad)


def test_a_run_that_diverges_exits_3_with_its_curve_so_far(tmp_path):
    """A strain rate far from quasi-static (2e4 /s: the upper platen at
    1 400 m/s) makes the grains crush into each other within a few steps; the
    engine stops (SimulationError), the command exits 3 and writes the curve
    up to there with summary.json status "diverged" and the engine's message."""
    folder = write_sample_folder(samples.hexagonal_lattice(10, 8), tmp_path / "sample")
    out = tmp_path / "out"
    r = RUNNER.invoke(app, ["test", "ucs", "--sample", str(folder), "--out", str(out), "--strain-rate", "2e4"])
    assert r.exit_code == 3
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "diverged" and s["stopped_by"] == "divergence" and "at step" in s["error"]
    assert (out / "curve.csv").is_file()


def test_a_test_table_runs_the_same_test_as_the_api(lattice):
    """A scenario file's [test] table (material_tests.run_section, ready for
    scenario.py to mount) runs the same test as the Python API: the same
    curve, bit for bit."""
    from grainlink.material_tests import run_section

    a = run_section({"kind": "ucs", "platen_friction": 0.1, "max_strain": 0.002}, lattice)
    b = gl.tests.ucs(lattice, settings=gl.tests.TestSettings(platen_friction=0.1, max_strain=0.002))
    for k in a.curve:
        assert np.array_equal(a.curve[k], b.curve[k], equal_nan=True)


@pytest.mark.parametrize("table, pattern", [
    ({"kind": "ucs", "strain_rate": -1.0}, r"test\.strain_rate: got -1\.0"),
    ({"kind": "ucss"}, r"test\.kind: got 'ucss'"),
    ({"kind": "ucs", "speed": 1.0}, r"test\.speed"),
    ({"kind": "biaxial", "confining": [1e6, -2.0]}, r"test\.confining\.1"),
    ({"kind": "ucs", "platen_friction": "0.3"}, r"test\.platen_friction"),
    ({}, r"test\.kind: .*required"),
])
def test_a_bad_test_table_is_refused_naming_its_key(table, pattern, lattice):
    import re

    from grainlink.material_tests import run_section

    with pytest.raises(gl.InputError) as e:
        run_section(table, lattice)
    assert re.search(pattern, str(e.value)), str(e.value)


def test_the_bench_script_prints_wall_time_and_particle_steps_per_s():
    """bench/material_tests.py at a small size: a line per test with its wall
    time and rate, and the JSON whose rate is discs × steps / wall."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "bench" / "material_tests.py"
    r = subprocess.run([sys.executable, str(script), "--rows", "8", "--cols", "6", "--disc-rows", "17", "--disc-cols", "15"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout.splitlines()[-1])
    assert [x["test"] for x in report["runs"]] == ["ucs", "brazilian"]
    for x in report["runs"]:
        assert x["particle_steps_per_s"] == pytest.approx(x["discs"] * x["steps"] / x["wall_s"], rel=1e-12)
        assert x["stopped_by"] == "post-peak"
    assert "M particle-steps/s" in r.stdout
