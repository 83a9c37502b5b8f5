"""Fragments, hull shape and the static stiffness solve, against cases
whose answer is known by hand."""

import numpy as np
import pytest

import grainlink as gl
from grainlink.analysis import convex_hull, core_shape, fragments, static_stiffness

R = 0.004


def test_fragments_are_the_components_through_intact_bonds():
    rows = np.array([[0, 1], [1, 2], [3, 4], [2, 3]])
    assert list(fragments(6, rows, np.array([True, True, True, False]))) == [0, 0, 0, 1, 1, 2]
    assert len(set(fragments(6, rows, np.ones(4, bool)))) == 2


def test_a_lattice_triangle_is_triangular_and_a_rhombus_is_not():
    # Rows of 4, 3, 2, 1 discs, each row half a spacing further right.
    tri = np.array([(R * (2 * c + r), R * np.sqrt(3) * r) for r in range(4) for c in range(4 - r)])
    s = core_shape(tri)
    assert s["is_triangular"] and s["hull_corners"] == 3 and s["triangle_fill"] == pytest.approx(1.0)
    rhombus, _ = gl.samples.triangular_rows((3, 3, 3), R, shifted=(False, True, False))
    assert not core_shape(rhombus)["is_triangular"]
    assert len(convex_hull(np.array([[0, 0], [1, 0], [2, 0], [1, 1]]))) == 3  # collinear point left out


def test_static_stiffness_of_a_column_is_three_springs_in_series():
    # Platen, compressed bond, platen: each 200e6 N/m in series -> 200e6 / 3.
    s = gl.Sample.from_arrays([[0, R], [0, 3 * R]], [R, R])
    assert static_stiffness(s) == pytest.approx(200e6 / 3, rel=1e-12)


def test_static_stiffness_matches_the_engine_relaxed_at_small_load():
    # Independent check of the two methods: the engine, loaded by 2 µm and
    # relaxed to rest, against the linear solve (geometric nonlinearity is
    # ~6% per mm of travel, so ~1e-4 here).
    s = gl.samples.delenne2002(rows=(3, 2, 3))
    sim = gl.Simulation(s, platens=gl.samples.platens_around(s, 0.01), local_damping=0.7, friction=0.0)
    sim.run(int(round(2e-6 / (0.01 * sim.dt))))
    sim.set_platen_velocity(1, (0.0, 0.0))
    sim.run(100_000)
    k = sim.platen_normal_forces[1] / -sim.platen_displacements[1, 1]
    assert k == pytest.approx(static_stiffness(s), rel=5e-4)
