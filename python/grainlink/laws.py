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
from typing import Any

from grainlink import _core
from grainlink._core import InputError

_SCHEMA = json.loads(_core.config_schema())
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

__all__ = ["Law", "from_dict", *_CLASSES]


def engine_default(key: str) -> Any:
    """The engine's default of a top-level config key (its schema is the one
    declaration): ``engine_default("dt_fraction")``."""
    return _SCHEMA["properties"][key]["default"]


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
