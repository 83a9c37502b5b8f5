"""The virtual doublet laboratory (issue: doublet tests, envelope,
calibration, more laws). Expected values: MODEL.md §3-4."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import grainlink as gl
from grainlink import lab
from grainlink.calibration import calibrate, synthetic_trials
from grainlink.materials import BondMaterial

PAPER = {"traction": (10.8e6, 1500.0), "compression": (200e6, None), "shear": (4.2e6, 900.0), "torque": (101.0, 2.9)}


def cli(*args):
    return subprocess.run([sys.executable, "-m", "grainlink.cli", *args], capture_output=True, text=True)


@pytest.mark.parametrize("mode", lab.MODES)
def test_doublet_slopes_and_thresholds_match_the_paper_within_1_percent(mode, tmp_path):
    r = cli("doublet", mode, "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    slope, threshold = PAPER[mode]
    assert s["slope"] == pytest.approx(slope, rel=0.01)
    if threshold is None:
        assert s["threshold"] is None and not s["broken"]  # compression does not break
    else:
        assert s["threshold"] == pytest.approx(threshold, rel=0.01)
    with open(tmp_path / "curve.csv") as f:
        header = next(csv.reader(f))
    assert header == (["rotation_rad", "moment_Nm"] if mode == "torque" else ["displacement_m", "force_N"])
    assert (tmp_path / "curve.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("mode", ["traction", "shear", "torque"])
def test_softening_bond_shows_its_branch_and_dissipates_the_fracture_energy(mode):
    # MODEL.md §3 asks for a ductile law; its work to failure is G_f (triangle area), within 1%.
    g_f = 0.4
    mat = BondMaterial(bond_law=gl.laws.LinearSoftening(fracture_energy=g_f))
    r = lab.doublet(mode, mat)
    assert r.broken
    slope, threshold = PAPER[mode]
    assert r.threshold == pytest.approx(threshold, rel=0.01)
    assert r.slope == pytest.approx(slope, rel=0.01)
    ip = int(np.argmax(r.force))
    after = r.force[ip + 1:]
    assert len(after) > 100 and (after > 0.1 * threshold).sum() > 50, "a softening branch, not a drop"
    assert np.all(np.diff(after[after > 0.02 * threshold]) < 0), "the load falls monotonically"
    assert r.dissipated == pytest.approx(g_f, rel=0.01)
    # The work done on the doublet (area under the curve) is the same G_f.
    work = np.trapezoid(r.force, r.displacement)
    assert work == pytest.approx(g_f, rel=0.01)


def test_the_brittle_law_stays_the_default():
    assert BondMaterial().bond_law == gl.laws.LinearElasticBrittle()
    r = lab.doublet("traction")
    assert r.force[-1] < 0.01 * r.threshold  # a sharp drop to zero at the threshold


@pytest.mark.parametrize("criterion", ["paraboloid", "linear_sum", "separate_thresholds", "mohr_coulomb"])
def test_envelope_points_lie_on_the_analytic_surface(criterion, tmp_path):
    r = cli("envelope", "--criterion", criterion, "--paths", "12", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["criterion"]["type"] == criterion
    assert s["points"] > 30
    assert s["max_relative_distance"] < 0.01
    data = np.genfromtxt(tmp_path / "points.csv", delimiter=",", names=True, dtype=None, encoding=None)
    assert data.dtype.names[:3] == ("fn_N", "ft_N", "m_Nm")
    assert (tmp_path / "envelope.png").exists()


def test_envelope_distance_is_measured_against_an_independent_formula():
    # The paraboloid, written out here: at a rupture point (f_t/900)² + (M/2.9)² + f_n/1500 ≈ 1.
    points, _ = lab.envelope(per_section=8, spatial=8)
    zeta = (points[:, 1] / 900) ** 2 + (points[:, 2] / 2.9) ** 2 + points[:, 0] / 1500 - 1
    assert np.all(zeta >= -1e-12) and np.all(zeta < 0.01)


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    folder = tmp_path_factory.mktemp("measured")
    truth = synthetic_trials(folder, seed=7)
    return folder, truth


def test_calibration_recovers_synthetic_trials_within_2_percent(measured, tmp_path):
    folder, truth = measured
    r = cli("calibrate", str(folder), "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    table = json.loads((tmp_path / "calibration.json").read_text())
    assert set(table) == {"traction", "compression", "shear", "torque"}
    for test, trials in truth.items():
        row = table[test]
        assert row["trials"] == len(trials) == 10
        k_true = np.mean([k for k, _ in trials])
        assert row["stiffness"] == pytest.approx(k_true, rel=0.02)
        assert row["stiffness_std"] == pytest.approx(np.std([k for k, _ in trials], ddof=1), rel=0.5)
        if test == "compression":
            assert row["threshold"] is None
        else:
            assert row["threshold"] == pytest.approx(np.mean([f for _, f in trials]), rel=0.02)
    _, _, fits = calibrate(folder, warn=lambda m: None)
    for test, fit in fits.items():
        for t, (k, f) in zip(fit.trials, truth[test]):
            assert t.slope == pytest.approx(k, rel=0.02), t.path
            if f is not None:
                assert t.threshold == pytest.approx(f, rel=0.02), t.path
    assert (tmp_path / "report.md").exists() and (tmp_path / "torque.png").exists()


def test_a_calibrated_material_loads_into_the_doublet(measured, tmp_path):
    folder, _ = measured
    material, table, _ = calibrate(folder, warn=lambda m: None)
    path = material.save(tmp_path / "material.toml")
    loaded = BondMaterial.load(path)
    assert loaded.bond_law == material.bond_law and loaded.criterion == material.criterion
    r = cli("doublet", "shear", "--material", str(path), "--out", str(tmp_path / "shear"))
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "shear" / "summary.json").read_text())
    assert s["slope"] == pytest.approx(table["shear"]["stiffness"], rel=0.01)
    assert s["threshold"] == pytest.approx(table["shear"]["threshold"], rel=0.01)


def test_bad_trial_files_are_skipped_with_a_message(tmp_path):
    synthetic_trials(tmp_path, trials=3, seed=2)
    (tmp_path / "shear" / "broken.csv").write_text("displacement_m,force_N\n0.0,1.0\nabc,2\n")
    (tmp_path / "shear" / "wrong.csv").write_text("time_s,force_N\n" + "\n".join(f"{i},{i}" for i in range(20)))
    (tmp_path / "shear" / "short.csv").write_text("displacement_m,force_N\n0,0\n1,1\n")
    warnings = []
    _, table, _ = calibrate(tmp_path, warn=warnings.append)
    assert table["shear"]["trials"] == 3
    text = "\n".join(warnings)
    assert "broken.csv: line 3" in text and "not two numbers" in text
    assert "wrong.csv: has columns ['time_s', 'force_N'], expected ['displacement_m', 'force_N']" in text
    assert "short.csv: has 2 data rows, expected at least 10" in text


def test_missing_measurements_exit_2_and_write_nothing(tmp_path):
    synthetic_trials(tmp_path / "m", trials=2, seed=3)
    import shutil

    shutil.rmtree(tmp_path / "m" / "torque")
    r = cli("calibrate", str(tmp_path / "m"), "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    assert "torque" in r.stderr and "is missing" in r.stderr
    assert not (tmp_path / "out").exists()


def test_material_file_errors_name_the_key(tmp_path):
    p = tmp_path / "m.toml"
    p.write_text('[bond_lw]\ntype = "linear_elastic_brittle"\n')
    with pytest.raises(gl.InputError, match=r"invalid section \[bond_lw\]; did you mean \[bond_law\]"):
        BondMaterial.load(p)
    p.write_text('[criterion]\ntype = "parabola"\n')
    with pytest.raises(gl.InputError, match=r"criterion\.type: got 'parabola'.*did you mean 'paraboloid'"):
        BondMaterial.load(p)
    r = cli("doublet", "traction", "--material", str(tmp_path / "none.toml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "does not exist" in r.stderr
