"""VTK snapshots for ParaView, through meshio: grains as points (vertex
cells) with radius, velocity, angle and fragment id; bonds as lines with
their state and ζ; a .pvd collection per series to play them in time."""

from __future__ import annotations

from pathlib import Path

from numpy.typing import ArrayLike

import meshio
import numpy as np

from grainlink.io import atomic_target, atomic_write_text


def _points(positions: np.ndarray) -> np.ndarray:
    return np.column_stack([positions, np.zeros(len(positions))])


def write_grains(path: Path, positions: np.ndarray, radii: ArrayLike, velocities: ArrayLike, angles: ArrayLike, ids: ArrayLike,
                 fragment: ArrayLike) -> Path:
    n = len(positions)
    mesh = meshio.Mesh(
        _points(positions),
        [("vertex", np.arange(n).reshape(-1, 1))],
        point_data={
            "radius": np.asarray(radii, dtype=float),
            "velocity": _points(np.asarray(velocities, dtype=float)),
            "angle": np.asarray(angles, dtype=float),
            "id": np.asarray(ids, dtype=np.int64),
            "fragment": np.asarray(fragment, dtype=np.int64),
        },
    )
    with atomic_target(path) as tmp:
        meshio.write(tmp, mesh, file_format="vtu")
    return path


def write_bonds(path: Path, positions: np.ndarray, bond_rows: ArrayLike, intact: ArrayLike, zeta: ArrayLike, bond_ids: ArrayLike,
                damage: ArrayLike) -> Path:
    """Bonds as lines between the grains' centres. A sample without bonds is
    written as its points (vertex cells) and no line: a file of no cell at
    all is not read back by meshio (nor by some versions of ParaView)."""
    rows = np.asarray(bond_rows, dtype=np.int64).reshape(-1, 2)
    mesh = meshio.Mesh(
        _points(positions),
        [("line", rows)] if len(rows) else [("vertex", np.arange(len(positions)).reshape(-1, 1))],
        cell_data={
            "intact": [np.asarray(intact, dtype=np.int64)],
            "zeta": [np.nan_to_num(np.asarray(zeta, dtype=float), nan=-1.0)],
            "id": [np.asarray(bond_ids, dtype=np.int64)],
            "damage": [np.asarray(damage, dtype=float)],
        } if len(rows) else {},
    )
    with atomic_target(path) as tmp:
        meshio.write(tmp, mesh, file_format="vtu")
    return path


def write_collection(path: Path, entries: list[tuple[float, str]]) -> Path:
    """A ParaView .pvd listing (time, file) pairs."""
    body = "\n".join(f'    <DataSet timestep="{t!r}" part="0" file="{f}"/>' for t, f in entries)
    return atomic_write_text(path, f'<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n{body}\n  </Collection>\n</VTKFile>\n')
