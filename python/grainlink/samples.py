"""Sample generators.

``delenne2002`` builds the paper's 33-cylinder sample as MODEL.md §7
decides (the figure is not in the text we have): six rows, bottom to top,
alternating 6 and 5 tangent discs of diameter 8 mm on a triangular lattice;
discs numbered 1 to 33 row by row from the bottom, left to right; every
tangent pair bonded (77 bonds). Layout and numbering are parameters.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from grainlink._core import InputError
from grainlink.sample import Platen, Sample

#: The paper's sample: rows of 6 and 5 discs, bottom to top (MODEL.md §7).
DELENNE2002_ROWS = (6, 5, 6, 5, 6, 5)
#: The paper's cylinders: diameter 8 mm (MODEL.md §1).
DELENNE2002_RADIUS = 0.004
#: The defects of the paper's second series (Fig. 6(b)).
DELENNE2002_DEFECTS = (12, 13, 18, 19)


def triangular_rows(rows: Sequence[int], radius: float, shifted: Sequence[bool] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Centres of tangent discs on a triangular lattice, row by row.

    rows: number of discs in each row, bottom to top; shifted: whether each
    row starts half a spacing (one radius) to the right; default: rows with
    fewer discs than the first are shifted. Returns (centres (N, 2) m,
    numbers (N,)) with discs numbered from 1 row by row from the bottom, left
    to right; the lowest disc touches y = 0 and the leftmost x = 0.
    """
    if not radius > 0:
        raise InputError(f"invalid radius: got {radius}, expected a radius > 0 (m)")
    rows = [int(n) for n in rows]
    if not rows or min(rows) < 1:
        raise InputError(f"invalid rows: got {rows}, expected a non-empty list of counts ≥ 1")
    if shifted is None:
        shifted = [n < rows[0] for n in rows]
    if len(shifted) != len(rows):
        raise InputError(f"invalid shifted: got {len(shifted)} values, expected one per row ({len(rows)})")
    pitch = 2.0 * radius
    rise = radius * np.sqrt(3.0)
    centres = []
    for r, (n, s) in enumerate(zip(rows, shifted)):
        x0 = radius + (radius if s else 0.0)
        for c in range(n):
            centres.append((x0 + c * pitch, radius + r * rise))
    return np.array(centres, dtype=np.float64), np.arange(1, len(centres) + 1, dtype=np.uint64)


def delenne2002(
    defect: int | Iterable[int] | None = None,
    *,
    rows: Sequence[int] = DELENNE2002_ROWS,
    radius: float = DELENNE2002_RADIUS,
    shifted: Sequence[bool] | None = None,
    gap_tolerance: float = 1e-9,
) -> Sample:
    """The paper's 33-disc sample (MODEL.md §7), with the discs numbered in
    ``defect`` removed (the paper: 12, 13, 18 or 19). Grain ids are the disc
    numbers; every tangent pair of the remaining discs is bonded."""
    centres, numbers = triangular_rows(rows, radius, shifted)
    removed = [] if defect is None else [defect] if np.isscalar(defect) or not isinstance(defect, Iterable) else list(defect)
    n = len(numbers)
    for d in removed:
        if not (isinstance(d, (int, np.integer)) and 1 <= d <= n):
            raise InputError(f"invalid defect: got {d!r}, expected a disc number from 1 to {n}")
    keep = ~np.isin(numbers, np.array(removed, dtype=np.uint64))
    if not keep.any():
        raise InputError(f"invalid defect: got {defect!r}, which removes all {n} discs; expected at least one disc left")
    return Sample.from_arrays(centres[keep], np.full(int(keep.sum()), radius), ids=numbers[keep], bonds="contacts", gap_tolerance=gap_tolerance)


def platens_around(sample: Sample, top_velocity: float = 0.0, material: int = 0) -> list[Platen]:
    """Two horizontal platens touching the sample (no overlap): the lower one
    fixed, the upper one moving down at ``top_velocity`` (m/s). Index 0 is the
    lower platen, 1 the upper."""
    low = float(np.min(sample.positions[:, 1] - sample.radii))
    high = float(np.max(sample.positions[:, 1] + sample.radii))
    return [
        Platen(point=(0.0, low), normal=(0.0, 1.0), velocity=(0.0, 0.0), material=material),
        Platen(point=(0.0, high), normal=(0.0, -1.0), velocity=(0.0, -float(top_velocity)), material=material),
    ]


def random_packing(n: int, r_min: float = 0.002, r_max: float = 0.004, width: float | None = None, seed: int = 0,
                   bonded: bool = True, gap_tolerance: float | None = None) -> Sample:
    """A random polydisperse packing of ``n`` discs, radii uniform in
    [r_min, r_max] (m), by sequential deposition (Visscher & Bolsterli 1972):
    each disc falls at a random abscissa into a box of the given width (m;
    default: about square) and rolls down on the pile until it rests on two
    discs, a disc and a wall, or the floor. Deterministic from ``seed``;
    packing fraction about 0.8 in the bulk. ``bonded``: bonds every pair
    within ``gap_tolerance`` (m; default 1e-9 r_min: the tangent supports)."""
    from grainlink import _core

    if n < 1:
        raise InputError(f"invalid n: got {n}, expected at least 1 disc")
    if width is None:
        r_mean = 0.5 * (r_min + r_max)
        width = max(2.2 * r_max, float(np.sqrt(n * np.pi * r_mean**2 / 0.8)))
    centres, radii = _core.deposit(int(n), float(r_min), float(r_max), float(width), int(seed))
    tol = 1e-9 * r_min if gap_tolerance is None else gap_tolerance
    return Sample.from_arrays(centres, radii, bonds="contacts" if bonded else None, gap_tolerance=tol)


def hexagonal_lattice(rows: int, cols: int, radius: float = 0.004, shape: str | Sequence[tuple[float, float]] | None = None,
                      gap_tolerance: float = 1e-9) -> Sample:
    """A bonded hexagonal lattice of tangent discs: ``rows`` × ``cols`` sites
    (odd rows shifted by one radius, rows √3 r apart), every tangent pair
    bonded. ``shape`` keeps the discs whose centres lie inside it: None (the
    whole rectangle), ``"disc"`` (the largest circle in the rectangle), or a
    polygon as a list of (x, y) vertices (m). Ids are 1..N in row order."""
    if rows < 1 or cols < 1:
        raise InputError(f"invalid lattice size: got {rows} × {cols}, expected at least 1 × 1")
    centres, _ = triangular_rows([cols] * rows, radius, shifted=[r % 2 == 1 for r in range(rows)])
    if shape is None:
        keep = np.ones(len(centres), dtype=bool)
    elif isinstance(shape, str):
        if shape != "disc":
            raise InputError(f"invalid shape: got {shape!r}, expected None, 'disc' or a list of polygon vertices")
        lo, hi = centres.min(axis=0), centres.max(axis=0)
        middle, reach = 0.5 * (lo + hi), 0.5 * float(np.min(hi - lo)) + 1e-9 * radius
        keep = np.linalg.norm(centres - middle, axis=1) <= reach
    else:
        from matplotlib.path import Path as Polygon

        vertices = np.asarray(shape, dtype=float)
        if vertices.ndim != 2 or vertices.shape[1] != 2 or len(vertices) < 3:
            raise InputError(f"invalid shape: got an array of shape {vertices.shape}, expected (K ≥ 3, 2) polygon vertices (m)")
        keep = Polygon(vertices).contains_points(centres)
    if not keep.any():
        raise InputError("invalid shape: it holds no disc centre of the lattice")
    kept = centres[keep]
    return Sample.from_arrays(kept, np.full(len(kept), radius), bonds="contacts", gap_tolerance=gap_tolerance)


def compacted(shape: str = "rectangle", *, width: float | None = None, height: float | None = None,
              diameter: float | None = None, vertices: Sequence[tuple[float, float]] | None = None, radius_min: float = 0.002, radius: float = 0.004,
              distribution: str = "uniform", radius_median: float | None = None, sigma: float = 0.25, table: Sequence[tuple[float, float]] | None = None,
              confining_stress: float = 1e5, gap_tolerance: float = 1e-9, length: float = 0.06, seed: int = 0) -> Sample:
    """A dense isotropic bonded sample (the scenario generator ``compacted``,
    docs/material-tests.md): discs of the size distribution (``uniform`` in
    [radius_min, radius] (m), ``lognormal`` of median ``radius_median`` (m)
    and σ of ln r ``sigma``, truncated to it, or ``table`` of [radius_m,
    mass_fraction] rows) placed at random in a rectangle (width × height,
    m), a disc (diameter, m) or a polygon (vertices, m), compacted without
    friction by radius expansion to ``confining_stress`` (Pa), bonded at
    every contact (gap below ``gap_tolerance``, m). Deterministic from
    ``seed``. The report (sample.json's content) is ``.report``."""
    from pydantic import ValidationError

    from grainlink import genesis
    from grainlink.scenario import SampleSection, _explain

    keys = {"generator": "compacted", "shape": shape, "width": width, "height": height, "diameter": diameter,
            "vertices": None if vertices is None else [[float(x), float(y)] for x, y in vertices], "radius_min": radius_min,
            "radius": radius, "distribution": distribution, "radius_median": radius_median, "sigma": sigma, "table": table,
            "confining_stress": confining_stress, "gap_tolerance": gap_tolerance, "length": length}
    try:
        section = SampleSection.model_validate({k: v for k, v in keys.items() if v is not None})
    except ValidationError as e:
        raise InputError(_explain(e).replace("scenario key sample.", "")) from None
    try:
        return genesis.build(section, int(seed))
    except InputError as e:
        raise InputError(str(e).replace("scenario key sample.", "")) from None
