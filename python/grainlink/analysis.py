"""Analysis of results: fragments, the intact core and its shape, and an
independent static estimate of a bonded sample's stiffness."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError

from grainlink.sample import Sample

if TYPE_CHECKING:
    from grainlink.laws import Law


def fragments(n_grains: int, bond_rows: np.ndarray, intact: np.ndarray) -> np.ndarray:
    """Fragment label of each grain (row): the connected components of the
    grains through intact bonds. ``bond_rows`` (M, 2) holds grain rows.
    Labels are 0..F-1, numbered by the smallest row they contain."""
    if n_grains == 0:
        return np.zeros(0, dtype=np.intp)
    rows = np.asarray(bond_rows, dtype=np.intp).reshape(-1, 2)[np.asarray(intact, dtype=bool)]
    graph = coo_matrix((np.ones(len(rows)), (rows[:, 0], rows[:, 1])), shape=(n_grains, n_grains))
    _, components = connected_components(graph, directed=False)
    # Renumber by first appearance in row order, i.e. by each fragment's
    # smallest row, whatever order scipy gives its components.
    _, first = np.unique(components, return_index=True)
    order = np.empty(len(first), dtype=np.intp)
    order[np.argsort(first)] = np.arange(len(first))
    return order[components]


def _cross(pts: np.ndarray, o: int, a: int, b: int) -> float:
    return float((pts[a, 0] - pts[o, 0]) * (pts[b, 1] - pts[o, 1]) - (pts[a, 1] - pts[o, 1]) * (pts[b, 0] - pts[o, 0]))


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Indices of the convex hull's vertices, counter-clockwise from the
    point of smallest x (then smallest y); points on an edge (collinear to
    within 1e-9 of the squared extent) are left out. Fewer than 3 points:
    all of them, in order; all points on one line: its two ends."""
    pts = np.asarray(points, dtype=float)
    if len(pts) < 3:
        return np.arange(len(pts))
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    tol = 1e-9 * np.ptp(pts, axis=0).max() ** 2
    ends = np.array([order[0], order[-1]])
    first, last = pts[order[0]], pts[order[-1]]
    line = (last[0] - first[0]) * (pts[:, 1] - first[1]) - (last[1] - first[1]) * (pts[:, 0] - first[0])
    if np.all(np.abs(line) <= tol):  # all points on one line (or one point): no area
        return ends
    try:
        hull = [int(v) for v in ConvexHull(pts).vertices]  # counter-clockwise in 2D
    except QhullError:
        return ends
    # Qhull keeps corners whose turn is above its round-off; leave out those
    # that turn by no more than the tolerance, the straightest first.
    while len(hull) > 3:
        turns = [_cross(pts, hull[k - 1], hull[k], hull[(k + 1) % len(hull)]) for k in range(len(hull))]
        k = int(np.argmin(turns))
        if turns[k] > tol:
            break
        del hull[k]
    # Start from the smallest point in (x, y) order, and of points given more
    # than once name the one the monotone chain (Andrew 1979) names: the
    # first in that order on the upper chain and at the start, the last on
    # the lower chain and at its end.
    rank = np.empty(len(pts), dtype=np.intp)
    rank[order] = np.arange(len(pts))
    start = int(np.argmin(rank[hull]))
    hull = hull[start:] + hull[:start]
    sorted_pts = pts[order]
    new_group = np.r_[True, np.any(sorted_pts[1:] != sorted_pts[:-1], axis=1)]
    group = np.cumsum(new_group) - 1
    group_first = np.flatnonzero(new_group)
    group_last = np.r_[group_first[1:] - 1, len(pts) - 1]
    end = int(np.argmax(rank[hull]))
    named = []
    for k, v in enumerate(hull):
        g = group[rank[v]]
        lower = 0 < k <= end
        named.append(order[group_last[g] if lower else group_first[g]])
    return np.array(named)


def polygon_area(points: np.ndarray) -> float:
    x, y = np.asarray(points, dtype=float).T
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def core_shape(centres: np.ndarray) -> dict[str, Any]:
    """The convex hull of a fragment's centres and whether it is triangular.

    The test: the hull of the centres, collinear points left out, has exactly
    three corners (for grains on a triangular lattice, a triangle of grains
    has a hull with three corners and grains along its sides), and a
    non-zero area. Also reported: ``triangle_fill``, the area of the largest
    triangle on the hull's corners over the hull's area (1 for a triangle)."""
    centres = np.asarray(centres, dtype=float)
    hull = convex_hull(centres) if len(centres) >= 3 else np.arange(len(centres))
    corners = centres[hull]
    area = polygon_area(corners) if len(corners) >= 3 else 0.0
    best = 0.0
    n = len(corners)
    for a in range(n):
        for b in range(a + 1, n):
            for c in range(b + 1, n):
                best = max(best, polygon_area(corners[[a, b, c]]))
    triangular = bool(n == 3 and area > 0)
    return {
        "hull": corners.tolist(),
        "hull_corners": int(n),
        "hull_area_m2": float(area),
        "triangle_fill": float(best / area) if area > 0 else 0.0,
        "is_triangular": triangular,
    }


def static_stiffness(sample: Sample, bond_law: Law | None = None, platen_stiffness: float = 200e6,
                     platen_tangential_stiffness: float = 0.0, contact_tolerance: float = 1e-9) -> float:
    """Initial stiffness (N/m) of a bonded sample squeezed between two rigid
    horizontal platens, by a static linear solve: :func:`static_response`'s
    ``stiffness_N_per_m``."""
    stiffness: float = static_response(sample, bond_law, platen_stiffness, platen_tangential_stiffness, contact_tolerance)["stiffness_N_per_m"]
    return stiffness


def static_response(sample: Sample, bond_law: Law | None = None, platen_stiffness: float = 200e6,
                    platen_tangential_stiffness: float = 0.0, contact_tolerance: float = 1e-9) -> dict[str, Any]:
    """Initial stiffness (N/m) of a bonded sample squeezed between two rigid
    horizontal platens, by a static linear solve (an independent method: no
    time integration, no engine).

    The bonds' energy ½Ψ_n d_n² + ½Ψ_t d_t² + ½Ψ_γ γ² (Eq. 4) is linearised
    about the reference state, with d_n = (u_j − u_i)·n,
    d_t = (u_j − u_i)·t − R_i θ_i − R_j θ_j, γ = θ_i − θ_j; each bond takes
    the traction or compression Ψ_n of the sign of its d_n (iterated until the
    signs are consistent: the law is bilinear). Grains touching a platen get
    its penalty spring ``platen_stiffness`` on the normal and
    ``platen_tangential_stiffness`` on the sliding of their contact point (0:
    frictionless platens, as the force–velocity friction is at rest; k_t: the
    elastic–frictional spring sticking). The upper platen moves down by a
    unit displacement; the stiffness is the force it then carries.

    Returns ``stiffness_N_per_m`` and ``displacement`` (N, 3): each grain's
    (u_x m, u_y m, θ rad) per metre of platen travel, in the sample's order."""
    from grainlink import laws

    law = (bond_law or laws.LinearElasticBrittle()).to_dict()
    pos, rad = sample.positions, sample.radii
    n = len(pos)
    row = {int(g): k for k, g in enumerate(sample.ids)}
    pairs = np.array([(row[int(i)], row[int(j)]) for _, i, j in sample.bonds], dtype=int).reshape(-1, 2)
    bottom = np.flatnonzero(pos[:, 1] - rad <= pos[:, 1].min() - rad[np.argmin(pos[:, 1])] + contact_tolerance)
    ytop = np.max(pos[:, 1] + rad)
    top = np.flatnonzero(pos[:, 1] + rad >= ytop - contact_tolerance)
    ndof = 3 * n

    def assemble(tension: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        K = np.zeros((ndof, ndof))
        for b, (i, j) in enumerate(pairs):
            c = pos[j] - pos[i]
            nn = c / np.linalg.norm(c)
            t = np.array([-nn[1], nn[0]])
            Bn = np.zeros(ndof)
            Bt = np.zeros(ndof)
            Bg = np.zeros(ndof)
            Bn[3 * i:3 * i + 2] = -nn
            Bn[3 * j:3 * j + 2] = nn
            Bt[3 * i:3 * i + 2] = -t
            Bt[3 * j:3 * j + 2] = t
            Bt[3 * i + 2] = -rad[i]
            Bt[3 * j + 2] = -rad[j]
            Bg[3 * i + 2] = 1.0
            Bg[3 * j + 2] = -1.0
            kn = law["tensile_stiffness"] if tension[b] else law["compressive_stiffness"]
            K += kn * np.outer(Bn, Bn) + law["shear_stiffness"] * np.outer(Bt, Bt) + law["rotational_stiffness"] * np.outer(Bg, Bg)
        f = np.zeros(ndof)
        for k in bottom:  # overlap δ = −u_y; sliding of the contact point u_x + R θ
            K[3 * k + 1, 3 * k + 1] += platen_stiffness
            if platen_tangential_stiffness > 0:
                B = np.zeros(ndof)
                B[3 * k] = 1.0
                B[3 * k + 2] = rad[k]
                K += platen_tangential_stiffness * np.outer(B, B)
        for k in top:  # overlap δ = 1 + u_y for a unit platen travel; sliding u_x − R θ
            K[3 * k + 1, 3 * k + 1] += platen_stiffness
            f[3 * k + 1] -= platen_stiffness
            if platen_tangential_stiffness > 0:
                B = np.zeros(ndof)
                B[3 * k] = 1.0
                B[3 * k + 2] = -rad[k]
                K += platen_tangential_stiffness * np.outer(B, B)
        if platen_tangential_stiffness == 0:
            # Frictionless platens leave the horizontal translation free: pin it.
            K[0, 0] += platen_stiffness
        return K, f

    tension = np.zeros(len(pairs), dtype=bool)
    for _ in range(50):
        K, f = assemble(tension)
        u = np.linalg.solve(K, f)
        dn = np.array([(u[3 * j:3 * j + 2] - u[3 * i:3 * i + 2]) @ ((pos[j] - pos[i]) / np.linalg.norm(pos[j] - pos[i])) for i, j in pairs])
        new = dn > 0
        if np.array_equal(new, tension):
            break
        tension = new
    return {"stiffness_N_per_m": float(sum(platen_stiffness * (1.0 + u[3 * k + 1]) for k in top)),
            "displacement": u.reshape(n, 3)}
