"""Reading a run's outputs back: ``Results(DIR)``. Works on old results: it
reads the files only."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def _read_table(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        return {}
    data = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="utf-8")
    if data.size == 0:
        with open(path) as f:
            names = f.readline().strip().split(",")
        return {n: np.array([]) for n in names}
    data = np.atleast_1d(data)
    return {n: np.asarray(data[n]) for n in data.dtype.names or ()}


def read_snapshots(folder: Path) -> list[tuple[float, str, str]]:
    """(time s, grains file, bonds file) of the snapshots the .pvd files of ``folder`` list."""
    import xml.etree.ElementTree as ET

    grains, bonds = Path(folder) / "grains.pvd", Path(folder) / "bonds.pvd"
    if not grains.is_file():
        return []
    g = [(float(d.get("timestep", "nan")), d.get("file", "")) for d in ET.parse(grains).iter("DataSet")]
    b = [d.get("file", "") for d in ET.parse(bonds).iter("DataSet")]
    return [(t, f, fb) for (t, f), fb in zip(g, b)]


class Results:
    """The outputs of ``grainlink run`` in a folder.

    ``series`` and ``events``: dicts of column name -> numpy array (SI, the
    column names carry the units); ``series_frame()`` and ``events_frame()``
    give pandas data frames when pandas is installed; ``manifest``: the run's
    manifest; ``snapshots``: list of (time s, grains file, bonds file);
    ``snapshot(k)``: the k-th snapshot read back with meshio."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        if not (self.folder / "manifest.json").is_file():
            raise FileNotFoundError(f"{self.folder} holds no grainlink run (no manifest.json)")

    @property
    def manifest(self) -> dict[str, Any]:
        manifest: dict[str, Any] = json.loads((self.folder / "manifest.json").read_text())
        return manifest

    @property
    def series(self) -> dict[str, np.ndarray]:
        return _read_table(self.folder / "series.csv")

    @property
    def events(self) -> dict[str, np.ndarray]:
        return _read_table(self.folder / "events.csv")

    def series_frame(self) -> Any:
        import pandas as pd

        return pd.read_csv(self.folder / "series.csv")

    def events_frame(self) -> Any:
        import pandas as pd

        return pd.read_csv(self.folder / "events.csv")

    @property
    def snapshots(self) -> list[tuple[float, str, str]]:
        return read_snapshots(self.folder)

    def snapshot(self, k: int = -1) -> tuple[Any, Any]:
        """(grains mesh, bonds mesh) of the k-th snapshot, read with meshio."""
        import meshio

        t, g, b = self.snapshots[k]
        return meshio.read(self.folder / g), meshio.read(self.folder / b)

    @property
    def state_file(self) -> Path:
        return self.folder / "state.json"
