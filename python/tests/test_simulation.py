"""The Simulation object: numpy views, a doublet through Python, events,
energies and bad input."""

import numpy as np
import pytest

import grainlink as gl
from grainlink import reproduce

R = 0.004


def doublet():
    s = gl.Sample.from_arrays([[0.0, 0.0], [2 * R, 0.0]], [R, R], fixed_translation=[True, True], fixed_rotation=[True, True])
    return gl.Simulation(s)


def test_state_views_have_the_documented_shapes(paper_sample):
    sim = gl.Simulation(paper_sample, platens=gl.samples.platens_around(paper_sample, 0.01))
    sim.run(10)
    n, m = 33, 77
    assert sim.positions.shape == (n, 2) and sim.velocities.shape == (n, 2) and sim.forces.shape == (n, 2)
    assert sim.angles.shape == (n,) and sim.angular_velocities.shape == (n,) and sim.torques.shape == (n,)
    assert sim.bond_loads.shape == (m, 3) and sim.bond_kinematics.shape == (m, 3) and sim.bond_intact.all()
    assert sim.platen_forces.shape == (2, 2)
    # Mass ρ π R² L (MODEL.md §1).
    assert sim.masses == pytest.approx(np.full(n, 2700 * np.pi * R**2 * 0.06), rel=1e-14)


def test_a_doublet_breaks_in_traction_at_1500_n_through_python():
    sim = doublet()
    v = 0.01
    sim.set_grain_velocity(2, (v, 0.0))
    sim.run_until(lambda s: s.broken_bonds > 0, max_steps=10_000_000, check_every=1000)
    (e,) = sim.events
    # MODEL.md §4: f_n^rupt = 1500 N, reached within one step's increment Ψ_n v dt.
    assert 1500.0 <= e.normal_force <= 1500.0 + 10.8e6 * v * sim.dt
    assert (e.grain_i, e.grain_j, e.bond_id) == (1, 2, 1)
    assert e.terms[0] >= 1.0 and e.zeta >= 0
    assert e.energy == pytest.approx(0.5 * e.normal_force**2 / 10.8e6, rel=1e-9)
    assert not sim.bond_intact[0]


def test_energy_balance_is_reported(paper_sample):
    v = 0.05
    sim = gl.Simulation(paper_sample, platens=gl.samples.platens_around(paper_sample, v), local_damping=0.3)
    # Quasi-static loading, before the first rupture (at step ~5 300): the
    # platens touch the sample at step 0, so the travel is v t.
    sim.run(2000)
    early = sim.kinetic_to_elastic()
    sim.run(2000)
    late = sim.kinetic_to_elastic()
    e = sim.energy()
    assert sim.broken_bonds == 0
    assert late == pytest.approx(e.kinetic / (e.elastic_bonds + e.elastic_contacts), rel=1e-12)
    # The grains follow the platen, none faster: the kinetic energy is at
    # most ½ M v² (measured: a steady 0.64 of it from step 500 on).
    assert 0 < e.kinetic <= 0.5 * sim.masses.sum() * v**2
    # That kinetic energy is steady while the elastic energy grows as the
    # travel squared (linear bonds and contacts, Eq. 4), so doubling the
    # travel divides the ratio by 4 (measured 4.0; 10 % allowed for the
    # kinetic energy's ripple), and it is under reproduce's quasi-static bound.
    assert late / early == pytest.approx(0.25, rel=0.1)
    assert late < reproduce.KINETIC_TO_ELASTIC_BOUND
    sim.run(16_000)
    e = sim.energy()
    assert e.external_work > 0
    assert abs(e.balance_error) < 5e-3 * e.external_work


def test_a_non_positive_radius_is_refused_naming_the_grain():
    with pytest.raises(gl.InputError, match=r"radius of grain id 2: got -0.004, expected a finite radius > 0"):
        gl.Simulation(gl.Sample.from_arrays([[0, 0], [1, 0]], [R, -R]))


def test_nan_coordinates_are_refused_naming_the_grain():
    with pytest.raises(gl.InputError, match=r"position of grain id 1: got \(NaN, 0\)"):
        gl.Simulation(gl.Sample.from_arrays([[np.nan, 0.0]], [R]))


def test_a_time_step_above_the_limit_is_refused():
    # The limit is 0.4 × the stable step 2/sqrt(λ_bound) (docs/theory.md, time step): 1.452e-6 s here.
    with pytest.raises(gl.InputError, match=r"time step dt = 1\.0+e-4 s is above the accepted limit 1\.45\d+e-6 s = 0\.4 × the stable step"):
        gl.Simulation(gl.Sample.from_arrays([[0, 0]], [R]), dt=1e-4)


def test_a_negative_thread_count_is_refused_and_zero_means_one_per_core():
    with pytest.raises(gl.InputError, match=r"invalid threads: got -1, expected an integer ≥ 1 \(0: one per core\)"):
        gl.Simulation(gl.Sample.from_arrays([[0, 0]], [R]), threads=-1)
    # 0 builds rayon's default pool: the run gives the same bits as one thread.
    sample = gl.samples.hexagonal_lattice(70, 70, R)
    runs = []
    for threads in (1, 0):
        sim = gl.Simulation(sample, threads=threads)
        sim.set_grain_velocity(int(sample.ids[0]), (0.5, 0.0))
        sim.run(50)
        runs.append(sim.positions.copy())
    assert np.array_equal(runs[0], runs[1])


def test_a_non_finite_velocity_is_refused_naming_the_grain():
    sim = gl.Simulation(gl.Sample.from_arrays([[0.0, 0.0], [2 * R, 0.0]], [R, R]))
    with pytest.raises(gl.InputError, match=r"velocity of grain id 1: got \(NaN, 0, 0\), expected finite values"):
        sim.set_grain_velocity(1, (np.nan, 0.0))


def test_outputs_keep_the_samples_order_when_the_engine_sorts_grains_in_space():
    # A random packing is made in placement order, far from spatial order;
    # with 3000 discs the engine renumbers its slots in Morton order at the
    # start (and every `sort_interval` steps), but every per-grain array
    # reads in the sample's order and every per-bond array in bond-id order.
    s = gl.samples.random_packing(3000, seed=4)
    sim = gl.Simulation(s, platens=gl.samples.platens_around(s, 0.05))
    np.testing.assert_array_equal(sim.ids, s.ids)
    np.testing.assert_array_equal(sim.positions, s.positions)
    np.testing.assert_array_equal(sim.radii, s.radii)
    assert np.all(np.diff(sim.bond_ids.astype(np.int64)) > 0)
    expected = {int(b[0]): tuple(sorted((int(b[1]), int(b[2])))) for b in s.bonds}
    got = {int(i): tuple(sorted(map(int, g))) for i, g in zip(sim.bond_ids, sim.bond_grains)}
    assert got == expected
    sim.run(2500)  # through two more sorts
    np.testing.assert_array_equal(sim.ids, s.ids)
    assert np.abs(sim.positions - s.positions).max() < 0.1 * s.radii.min()
