"""Bond laws, rupture criteria and contact laws as typed objects.

The classes are made from the engine's own schema (the Rust structs are the
one declaration of every parameter): each has the parameters of its law with
their defaults, units and docs, validates names on construction, and
serialises to the tagged dict used by the engine and scenario files,
``{"type": "linear_elastic_brittle", "tensile_stiffness": 10.8e6, ...}``.

The laws, listed below from the same schema when the module is imported:
"""

from __future__ import annotations

import difflib
import json
import math
from typing import TYPE_CHECKING, Any

from grainlink import _core
from grainlink._core import InputError
from grainlink.schema import CONFIG as _SCHEMA, engine_default
#: family name in the config -> name of its tagged enum in the schema
FAMILIES = {"bond_law": "BondLawKind", "criterion": "CriterionKind", "contact_law": "ContactLawKind"}


class Law:
    """Base of every law: a ``type`` tag and named float parameters."""

    type: str = ""
    family: str = ""
    _fields: dict[str, dict[str, Any]] = {}

    def __init__(self, **params: float) -> None:
        for name in params:
            if name not in self._fields:
                near = difflib.get_close_matches(name, list(self._fields), n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise InputError(
                    f"invalid {self.family}.{name}: {self.type} has no parameter {name!r}{hint} "
                    f"(expected one of {', '.join(self._fields)})"
                )
        for name, spec in self._fields.items():
            value = params.get(name, spec.get("default"))
            # Strict: a string is not a number, nor a boolean; NaN and infinities are refused.
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                unit = " ".join(spec.get("description", "").split())
                raise InputError(f"invalid {self.family}.{name}: got {value!r}, expected a finite number ({unit})")
            setattr(self, name, float(value))

    def to_dict(self) -> dict[str, Any]:
        """The tagged dict the engine and scenario files use."""
        return {"type": self.type, **{n: getattr(self, n) for n in self._fields}}

    def __repr__(self) -> str:
        args = ", ".join(f"{n}={getattr(self, n)!r}" for n in self._fields)
        return f"{type(self).__name__}({args})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Law) and self.to_dict() == other.to_dict()


def _camel(tag: str) -> str:
    return "".join(part.capitalize() for part in tag.split("_"))


def _make_classes() -> dict[str, type[Law]]:
    classes: dict[str, type[Law]] = {}
    for family, enum in FAMILIES.items():
        for variant in _SCHEMA["$defs"][enum]["oneOf"]:
            props = dict(variant["properties"])
            tag = props.pop("type")["const"]
            fields = {k: v for k, v in sorted(props.items())}
            doc = variant.get("description", "") + "\n\nParameters (SI):\n" + "\n".join(
                f"    {k} (default {v.get('default')}): {' '.join(v.get('description', '').split())}"
                for k, v in fields.items()
            )
            cls = type(_camel(tag), (Law,), {"type": tag, "family": family, "_fields": fields, "__doc__": doc})
            classes[cls.__name__] = cls
    return classes


_CLASSES = _make_classes()
globals().update(_CLASSES)

if TYPE_CHECKING:
    # The classes _make_classes makes from the engine's schema, declared for
    # type checkers: their parameters (python/tests/test_typing.py checks
    # these against the registry, so a new law or parameter fails it).
    class LinearElasticBrittle(Law):
        compressive_stiffness: float
        rotational_stiffness: float
        shear_stiffness: float
        tensile_stiffness: float

    class LinearSoftening(Law):
        compressive_stiffness: float
        fracture_energy: float
        rotational_stiffness: float
        shear_stiffness: float
        tensile_stiffness: float

    class Paraboloid(Law):
        moment_strength: float
        shear_strength: float
        tensile_strength: float

    class LinearSum(Law):
        moment_strength: float
        shear_strength: float
        tensile_strength: float

    class SeparateThresholds(Law):
        moment_strength: float
        shear_strength: float
        tensile_strength: float

    class MohrCoulomb(Law):
        cohesion: float
        friction: float
        moment_strength: float
        tensile_strength: float

    class ViscousCoulomb(Law):
        normal_stiffness: float
        regularisation_velocity: float

    class CundallStrack(Law):
        normal_stiffness: float
        tangential_stiffness: float

#: heading of each family in the module's list of laws
_FAMILY_TITLES = {"bond_law": "Bond laws", "criterion": "Rupture criteria", "contact_law": "Contact laws"}


def _list_of_laws() -> str:
    """Each family's classes with the first paragraph of their description."""
    lines = []
    for family, title in _FAMILY_TITLES.items():
        lines.append(f"\n{title} (``{family}``):\n")
        for cls in _CLASSES.values():
            if cls.family == family:
                summary = " ".join((cls.__doc__ or "").strip().split("\n\n")[0].split())
                lines.append(f"- ``{cls.__name__}`` (``{cls.type}``): {summary}")
    return "\n".join(lines) + "\n"


if __doc__ is not None:  # None under python -OO
    __doc__ += _list_of_laws()

__all__ = ["Law", "from_dict", "by_family", "types", "engine_default", "elastic_stiffness", "pure_strengths", *_CLASSES]


def by_family(family: str) -> list[type[Law]]:
    """The law classes of one family (``bond_law``, ``criterion``, ``contact_law``)."""
    return [c for c in _CLASSES.values() if c.family == family]


def from_dict(family: str, d: dict[str, Any]) -> Law:
    """Builds a law from its tagged dict, with a clear error for an unknown ``type``."""
    if family not in FAMILIES:
        raise InputError(f"invalid law family: got {family!r}, expected one of {', '.join(FAMILIES)}")
    d = dict(d)
    tag = d.pop("type", None)
    known = {c.type: c for c in by_family(family)}
    if tag not in known:
        near = difflib.get_close_matches(str(tag), list(known), n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise InputError(f"invalid {family}.type: got {tag!r}, expected one of {', '.join(known)}{hint}")
    return known[tag](**d)


def types(family: str) -> list[str]:
    """The ``type`` tags of one family, in the engine's order: what the CLI offers."""
    return [c.type for c in by_family(family)]


def elastic_stiffness(bond_law: Law) -> dict[str, float]:
    """The bond law's stiffness at the reference state, from the engine's own
    law (``BondLaw::elastic_stiffness``): ``tensile`` and ``compressive``
    (N/m, Ψ_n for d_n > 0 and < 0), ``shear`` (N/m) and ``rotational`` (N·m/rad)."""
    stiffness: dict[str, float] = json.loads(_core.bond_law_stiffness(json.dumps(bond_law.to_dict())))
    return stiffness


def pure_strengths(criterion: Law) -> tuple[float, float, float]:
    """The criterion's pure thresholds, from the engine's own criterion: the
    tensile force (N), the shear force (N) and the moment (N·m) at which a
    load along one axis alone reaches the rupture surface, 1 / s of the unit
    load (s the load factor, homogeneous of degree 1)."""
    import numpy as np

    s = _core.evaluate_criterion(json.dumps(criterion.to_dict()), np.eye(3))[:, 4]
    return float(1.0 / s[0]), float(1.0 / s[1]), float(1.0 / s[2])


#: The parameters that set a criterion's pure strength along each axis
#: (tension, shear, moment), by the names the criteria give them.
STRENGTH_NAMES = (("tensile_strength",), ("shear_strength", "cohesion"), ("moment_strength",))


def with_strengths(criterion_type: str, like: Law) -> Law:
    """The criterion ``criterion_type`` with the pure strengths of ``like``
    (``STRENGTH_NAMES``), its other parameters at their defaults: the same
    material under another criterion (``grainlink envelope --criterion``)."""
    cls = {c.type: c for c in by_family("criterion")}.get(criterion_type)
    if cls is None:
        raise InputError(f"invalid criterion.type: got {criterion_type!r}, expected one of {', '.join(types('criterion'))}")
    given = like.to_dict()
    params = {}
    for names in STRENGTH_NAMES:
        value = next((given[n] for n in names if n in given), None)
        target = next((n for n in names if n in cls._fields), None)
        if value is not None and target is not None:
            params[target] = value
    return cls(**params)
