"""The engine's schema: the one declaration of every engine parameter.

The Rust structs of ``crates/grainlink/src/config.rs`` (and each law's) give,
through schemars, a JSON schema with every parameter's name, default, doc
(with its unit) and bounds; ``events.rs`` and ``energy.rs`` give the schema of
what the engine reports. The Python package reads them here: ``laws.py``
builds the law classes, ``scenario.py`` the engine keys of its sections,
``simulation.py`` its keyword defaults and its ``BondBroken`` and ``Energy``
records, ``scenario_doc.py`` the rows of docs/scenario.md. A parameter is
named by its dotted path in the engine's config: ``length``,
``materials.density``, ``friction.pairs.coefficient``."""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from grainlink import _core

#: The JSON schema of the engine's config (``Config`` in config.rs).
CONFIG: dict[str, Any] = json.loads(_core.config_schema())
#: The JSON schemas of the engine's reports, by name (``BondBroken``, ``EnergyReport``).
OUTPUTS: dict[str, dict[str, Any]] = json.loads(_core.output_schema())


def _resolve(node: dict[str, Any], root: dict[str, Any]) -> dict[str, Any]:
    """``node`` with a ``$ref`` (or an ``allOf`` of one ``$ref``) followed, its own keys kept."""
    ref = node.get("$ref") or (node["allOf"][0].get("$ref") if len(node.get("allOf", ())) == 1 else None)
    if ref is None:
        return node
    target = root["$defs"][ref.rsplit("/", 1)[-1]]
    return {**target, **{k: v for k, v in node.items() if k not in ("$ref", "allOf")}}


def engine_property(path: str) -> dict[str, Any]:
    """The schema of an engine parameter by its dotted path (an array's
    items are walked through: ``materials.density``)."""
    node: dict[str, Any] = CONFIG
    for part in path.split("."):
        node = _resolve(node, CONFIG)
        if node.get("type") == "array" and "items" in node:
            node = _resolve(node["items"], CONFIG)
        props = node.get("properties", {})
        if part not in props:
            raise KeyError(f"the engine's config has no parameter {path!r}")
        node = props[part]
    return _resolve(node, CONFIG)


def engine_default(path: str) -> Any:
    """The engine's default of a parameter: ``engine_default("dt_fraction")``.
    A key without one (a required key) raises KeyError."""
    prop = engine_property(path)
    if "default" not in prop:
        raise KeyError(f"the engine's parameter {path!r} has no default (it is required)")
    return prop["default"]


def engine_doc(path: str) -> str:
    """The engine's doc of a parameter on one line (its unit in parentheses)."""
    return " ".join(engine_property(path).get("description", "").split())


#: JSON schema bound keyword -> pydantic Field keyword.
_BOUNDS = {"minimum": "ge", "maximum": "le", "exclusiveMinimum": "gt", "exclusiveMaximum": "lt"}


def engine_bounds(path: str) -> dict[str, float]:
    """The engine's bounds of a number as pydantic keywords (``ge``, ``le``,
    ``gt``, ``lt``); the items' bounds for an array of numbers."""
    prop = engine_property(path)
    if prop.get("type") == "array" and isinstance(prop.get("items"), dict):
        prop = prop["items"]
    return {_BOUNDS[k]: v for k, v in prop.items() if k in _BOUNDS}


def engine_field(path: str, **overrides: Any) -> Any:
    """A pydantic Field with the engine's default, doc and bounds of ``path``
    (a required field without a default; an array's length, its items'
    bounds left to the annotation)."""
    from pydantic import Field

    prop = engine_property(path)
    kw: dict[str, Any] = {"description": engine_doc(path)}
    if prop.get("type") == "array":  # the items' bounds are the annotation's (``engine_bounds``)
        if "minItems" in prop:
            kw.update(min_length=prop["minItems"], max_length=prop.get("maxItems", prop["minItems"]))
    else:
        kw.update(engine_bounds(path))
    kw.update(overrides)
    default = prop.get("default", ...)
    if isinstance(default, (list, dict)):
        return Field(default_factory=lambda: json.loads(json.dumps(default)), **kw)
    return Field(default, **kw)


def record_class(name: str, schema_name: str, doc: str) -> type[Any]:
    """A frozen dataclass with the fields of one of the engine's reports
    (its field docs in the class doc), and ``from_json`` reading the
    engine's JSON of it: a point ``{"x", "y"}`` and an array become tuples,
    a non-finite float (written null) NaN."""
    schema = OUTPUTS[schema_name]
    props = schema["properties"]
    order = [k for k in schema.get("required", props) if k in props] + [k for k in props if k not in schema.get("required", ())]
    lines = [doc, "", "Fields (SI):"] + [f"    {k}: {' '.join(props[k].get('description', '').split())}" for k in order]
    cls = dataclasses.make_dataclass(name, [(k, Any) for k in order], frozen=True)
    cls.__doc__ = "\n".join(lines)
    cls.__module__ = "grainlink.simulation"

    def value(v: Any) -> Any:
        if v is None:
            return math.nan
        if isinstance(v, dict) and set(v) == {"x", "y"}:
            return (v["x"], v["y"])
        if isinstance(v, list):
            return tuple(v)
        return v

    def from_json(klass: type[Any], d: dict[str, Any]) -> Any:
        return klass(**{k: value(d[k]) for k in order})

    setattr(cls, "from_json", classmethod(from_json))
    return cls
