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


def brute_force_fragments(n, rows, intact):
    # Label propagation: every grain starts as its own label and takes the
    # smaller label of its intact bonds' other ends until nothing changes;
    # each label is then its fragment's smallest row, renumbered 0..F-1.
    label = list(range(n))
    changed = True
    while changed:
        changed = False
        for (i, j), ok in zip(rows, intact):
            if ok and label[i] != label[j]:
                label[i] = label[j] = min(label[i], label[j])
                changed = True
    smallest = sorted(set(label))
    return [smallest.index(x) for x in label]


def test_fragments_agree_with_a_brute_force_labelling():
    # Random graphs (isolated grains, repeated bonds, broken bonds): the
    # labels are exactly the brute force's, numbered by smallest row.
    rng = np.random.default_rng(20)
    for n in [0, 1, 2, 5, 17, 60]:
        for _ in range(30):
            m = int(rng.integers(0, 2 * n + 1)) if n else 0
            rows = rng.integers(0, max(n, 1), (m, 2)).reshape(-1, 2)
            intact = rng.random(m) < 0.6
            labels = fragments(n, rows, intact)
            assert labels.tolist() == brute_force_fragments(n, rows.tolist(), intact.tolist())
            assert labels.dtype.kind == "i"


def brute_force_hull_corners(pts):
    # A corner starts a hull edge (i, j), counter-clockwise: no point lies to
    # the right of the line i -> j, and every point on that line (within the
    # tolerance convex_hull documents, 1e-9 of the squared extent) lies
    # between i and j. O(n³), for distinct points.
    tol = 1e-9 * np.ptp(pts, axis=0).max() ** 2
    corners = set()
    for i in range(len(pts)):
        for j in range(len(pts)):
            if i == j:
                continue
            d = pts[j] - pts[i]
            rel = pts - pts[i]
            cross = d[0] * rel[:, 1] - d[1] * rel[:, 0]
            along = rel @ d
            on_line = np.abs(cross) <= tol
            span = along[on_line] / (d @ d)  # 0 at i, 1 at j, to round-off
            if np.all(cross >= -tol) and np.all((span >= -1e-12) & (span <= 1 + 1e-12)):
                corners.add(i)
    return corners


def test_the_hull_agrees_with_a_brute_force_one():
    # Random points, and pieces of a triangular lattice (points on the edges,
    # which are left out), turned and shifted, or nudged by 1e-12 m (the
    # points on an edge then off it by far less than the tolerance): the same
    # corners as the brute force, counter-clockwise, from the smallest point
    # in (x, y).
    rng = np.random.default_rng(21)
    lattice = np.array([(R * (2 * c + r), R * np.sqrt(3) * r) for r in range(6) for c in range(8 - r)])
    cases = [rng.random((n, 2)) for n in (3, 4, 10, 40) for _ in range(10)]
    for t in range(60):
        piece = lattice[rng.random(len(lattice)) < rng.uniform(0.3, 1.0)]
        turn = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        cases.append([piece @ turn + 0.3, piece, piece + rng.normal(0, 1e-12, piece.shape)][t % 3])
    for pts in cases:
        if len(pts) < 3 or len(brute_force_hull_corners(pts)) < 3:
            continue
        hull = convex_hull(pts)
        assert set(hull.tolist()) == brute_force_hull_corners(pts)
        start = min(hull, key=lambda k: (pts[k, 0], pts[k, 1]))
        assert hull[0] == start
        corners = pts[hull]
        a, b, c = corners, np.roll(corners, -1, axis=0), np.roll(corners, -2, axis=0)
        turns = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        assert np.all(turns > 0), "counter-clockwise, every corner a strict turn"


def test_degenerate_hulls_are_handled_as_before_scipy():
    # scipy's ConvexHull (Qhull) raises on these; convex_hull answers as the
    # monotone chain it replaced did: fewer than 3 points are their own hull,
    # points on one line give its two ends (smallest, largest in (x, y)), one
    # point given n times gives its first and last index.
    from scipy.spatial import ConvexHull, QhullError

    assert convex_hull(np.zeros((0, 2))).tolist() == []
    assert convex_hull(np.array([[1.0, 2.0]])).tolist() == [0]
    assert convex_hull(np.array([[1.0, 2.0], [0.0, 0.0]])).tolist() == [0, 1]
    line = np.array([[2.0, 5.0], [0.0, 1.0], [3.0, 7.0], [1.0, 3.0]])
    with pytest.raises(QhullError):
        ConvexHull(line)
    assert convex_hull(line).tolist() == [1, 2]
    same = np.repeat([[0.5, 0.25]], 4, axis=0)
    with pytest.raises(QhullError):
        ConvexHull(same)
    assert convex_hull(same).tolist() == [0, 3]
    assert core_shape(line)["hull_corners"] == 2 and not core_shape(line)["is_triangular"]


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
