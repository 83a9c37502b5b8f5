"""The paper's sample as MODEL.md §7 decides, and bonds at contacts."""

import numpy as np
import pytest

import grainlink as gl
from grainlink.sample import bonds_at_contacts

R = 0.004


def test_the_paper_sample_has_33_discs_and_77_bonds(paper_sample):
    # MODEL.md §7: rows of 6, 5, 6, 5, 6, 5 tangent discs, every tangent pair bonded.
    assert len(paper_sample) == 33
    assert len(paper_sample.bonds) == 77
    assert list(paper_sample.ids) == list(range(1, 34))
    d = np.linalg.norm(paper_sample.positions[:, None] - paper_sample.positions[None], axis=2)
    tangent = np.isclose(d, 2 * R, rtol=0, atol=1e-12)
    assert tangent.sum() // 2 == 77


def test_discs_are_numbered_row_by_row_from_the_bottom_left(paper_sample):
    p = {int(i): paper_sample.positions[k] for k, i in enumerate(paper_sample.ids)}
    assert p[1][1] == pytest.approx(R) and p[1][0] == pytest.approx(R)
    assert p[6][0] == pytest.approx(11 * R) and p[6][1] == pytest.approx(R)
    assert p[7][0] == pytest.approx(2 * R) and p[7][1] == pytest.approx(R + R * np.sqrt(3))
    # Defects 12, 13, 18, 19: the two leftmost discs of the two middle rows.
    assert p[12][1] == pytest.approx(p[13][1]) == pytest.approx(R + 2 * R * np.sqrt(3))
    assert p[12][0] < p[13][0] < p[14][0]
    assert p[18][1] == pytest.approx(p[19][1]) == pytest.approx(R + 3 * R * np.sqrt(3))
    assert p[18][0] == pytest.approx(2 * R)
    assert p[33][1] == pytest.approx(max(v[1] for v in p.values()))


@pytest.mark.parametrize("defect, lost", [(12, 3), (13, 6), (18, 5), (19, 6)])
def test_a_defect_removes_the_disc_and_its_bonds(defect, lost):
    # Disc 12 is on the left edge of a 6-row (3 neighbours), 18 the left end of a 5-row (5), 13 and 19 are inside (6).
    s = gl.samples.delenne2002(defect)
    assert len(s) == 32 and defect not in s.ids
    assert len(s.bonds) == 77 - lost
    assert not np.isin(defect, s.bonds[:, 1:])


@pytest.mark.parametrize("bad", [0, 34, -1, 2.5])
def test_a_defect_outside_1_33_is_refused(bad):
    with pytest.raises(gl.InputError, match=r"invalid defect: got .*expected a disc number from 1 to 33"):
        gl.samples.delenne2002(bad)


def test_the_layout_is_a_parameter():
    s = gl.samples.delenne2002(rows=(3, 2, 3))
    assert len(s) == 8 and len(s.bonds) == 2 + 1 + 2 + 4 + 4


def test_bonds_at_contacts_match_a_brute_force_search():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 0.05, size=(300, 2))
    rad = rng.uniform(0.001, 0.003, size=300)
    # Make some pairs exactly tangent.
    for k in range(0, 40, 2):
        n = rng.normal(size=2)
        n /= np.linalg.norm(n)
        pos[k + 1] = pos[k] + n * (rad[k] + rad[k + 1])
    tol = 1e-9
    fast = {tuple(p) for p in bonds_at_contacts(pos, rad, tol)}
    brute = {
        (i, j)
        for i in range(300)
        for j in range(i + 1, 300)
        if abs(np.linalg.norm(pos[j] - pos[i]) - rad[i] - rad[j]) <= tol
    }
    assert fast == brute and len(brute) >= 20


def test_random_packing_is_dense_bonded_deterministic_and_free_of_overlaps():
    # Sequential deposition (grainlink::deposit): every disc rests tangent to its supports.
    s = gl.samples.random_packing(2000, 0.002, 0.004, seed=5)
    assert len(s) == 2000 and np.all((s.radii >= 0.002) & (s.radii <= 0.004))
    pairs = gl._core.find_pairs(s.positions, s.radii, 0.0).astype(int)
    d = np.linalg.norm(s.positions[pairs[:, 1]] - s.positions[pairs[:, 0]], axis=1)
    assert np.all(d - s.radii[pairs[:, 0]] - s.radii[pairs[:, 1]] > -1e-12)
    assert 1.8 < len(s.bonds) / len(s) < 2.2  # two supports per disc
    again = gl.samples.random_packing(2000, 0.002, 0.004, seed=5)
    assert np.array_equal(s.positions, again.positions)
    assert not np.array_equal(s.positions, gl.samples.random_packing(2000, 0.002, 0.004, seed=6).positions)


def test_hexagonal_lattices_of_any_size_and_shape():
    full = gl.samples.hexagonal_lattice(10, 12, R)
    # Every tangent pair is bonded: the bonds are the pairs at 2R, counted by brute force.
    d = np.linalg.norm(full.positions[:, None] - full.positions[None], axis=2)
    assert len(full) == 120 and len(full.bonds) == (np.isclose(d, 2 * R, atol=1e-12).sum() // 2)
    disc = gl.samples.hexagonal_lattice(21, 21, R, shape="disc")
    centre = 0.5 * (disc.positions.min(axis=0) + disc.positions.max(axis=0))
    assert 250 < len(disc) < 21 * 21 and np.linalg.norm(disc.positions - centre, axis=1).max() <= 20 * R * 1.01
    tri = gl.samples.hexagonal_lattice(12, 12, R, shape=[(0, 0), (0.1, 0), (0.05, 0.09)])
    assert 20 < len(tri) < 144 and len(tri.bonds) > len(tri)
    with pytest.raises(gl.InputError, match="invalid shape"):
        gl.samples.hexagonal_lattice(3, 3, R, shape="star")
