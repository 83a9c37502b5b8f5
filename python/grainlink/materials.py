"""Material files: a bond law, a rupture criterion (and optionally a contact
law) with the doublet's grains, in TOML. ``grainlink calibrate`` writes them;
``--material`` and simulations read them.

```toml
[grain]                      # the doublet's cylinders
density = 2700.0             # kg/m³
radius = 0.004               # m
length = 0.06                # m

[bond_law]
type = "linear_elastic_brittle"
tensile_stiffness = 10.8e6   # N/m
...

[criterion]
type = "paraboloid"
tensile_strength = 1500.0    # N
...
```

Laws take the names and parameters of :mod:`grainlink.laws`; a missing
parameter takes its default."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomli_w

from grainlink import laws
from grainlink._core import InputError
from grainlink.inputs import read_toml
from grainlink.io import atomic_write_text
from grainlink.schema import engine_default

_SECTIONS = ("grain", "bond_law", "criterion", "contact_law")
#: The doublet's grains: the engine's default density and length, the paper's radius (m).
_GRAIN_KEYS = {"density": engine_default("materials.density"), "radius": 0.004, "length": engine_default("length")}


@dataclass
class BondMaterial:
    """Grains and the laws of their bonds. density kg/m³, radius m, length m."""

    bond_law: laws.Law = field(default_factory=lambda: laws.LinearElasticBrittle())
    criterion: laws.Law = field(default_factory=lambda: laws.Paraboloid())
    contact_law: laws.Law | None = None
    density: float = _GRAIN_KEYS["density"]
    radius: float = _GRAIN_KEYS["radius"]
    length: float = _GRAIN_KEYS["length"]

    @classmethod
    def load(cls, path: str | Path) -> "BondMaterial":
        """Reads a material file; errors name the file, the key and what was expected."""
        path = Path(path)
        data = read_toml(path, "material file")
        try:
            return cls.from_dict(data)
        except InputError as e:
            raise InputError(f"{path}: {e}") from None

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "BondMaterial":
        for key in data:
            if key not in _SECTIONS:
                near = difflib.get_close_matches(key, _SECTIONS, n=1)
                hint = f"; did you mean [{near[0]}]?" if near else ""
                raise InputError(f"invalid section [{key}]{hint} (expected {', '.join(_SECTIONS)})")
        grain = dict(data.get("grain", {}))
        for key in grain:
            if key not in _GRAIN_KEYS:
                near = difflib.get_close_matches(key, list(_GRAIN_KEYS), n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise InputError(f"invalid key grain.{key}{hint} (expected {', '.join(_GRAIN_KEYS)})")
        values = {k: grain.get(k, v) for k, v in _GRAIN_KEYS.items()}
        for k, v in values.items():
            if isinstance(v, bool) or not (isinstance(v, (int, float)) and 0 < v < float("inf")):
                raise InputError(f"invalid grain.{k}: got {v!r}, expected a finite number > 0 (SI)")
        return cls(
            bond_law=laws.from_dict("bond_law", data["bond_law"]) if "bond_law" in data else laws.LinearElasticBrittle(),
            criterion=laws.from_dict("criterion", data["criterion"]) if "criterion" in data else laws.Paraboloid(),
            contact_law=laws.from_dict("contact_law", data["contact_law"]) if "contact_law" in data else None,
            **{k: float(v) for k, v in values.items()},
        )

    def to_dict(self) -> dict[str, Any]:
        d = {
            "grain": {"density": self.density, "radius": self.radius, "length": self.length},
            "bond_law": self.bond_law.to_dict(),
            "criterion": self.criterion.to_dict(),
        }
        if self.contact_law is not None:
            d["contact_law"] = self.contact_law.to_dict()
        return d

    def dumps(self, header: str = "") -> str:
        lines = [f"# {line}" for line in header.splitlines()] if header else []
        return ("\n".join(lines) + "\n\n" if lines else "") + tomli_w.dumps(self.to_dict())

    def save(self, path: str | Path, header: str = "") -> Path:
        return atomic_write_text(path, self.dumps(header))
