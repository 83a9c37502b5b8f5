"""The declarations written for type checkers match what runs.

Some classes are made at import time from the engine's schema (the law
classes of laws.py, the BondBroken and Energy records of simulation.py) and
some names are imported on first use (grainlink/__init__.py): mypy cannot
see them, so each module declares them in an ``if TYPE_CHECKING:`` block.
These tests read those blocks with ``ast`` and compare them to the runtime
objects, so a new law, parameter or report field cannot leave them stale."""

import ast
import dataclasses
from pathlib import Path

import pytest

import grainlink
from grainlink import laws, simulation
from grainlink.schema import OUTPUTS

PACKAGE = Path(grainlink.__file__).parent


def _type_checking_block(module: str) -> list[ast.stmt]:
    tree = ast.parse((PACKAGE / module).read_text())
    blocks = [n for n in ast.walk(tree) if isinstance(n, ast.If) and isinstance(n.test, ast.Name) and n.test.id == "TYPE_CHECKING"]
    assert blocks, module
    return [node for block in blocks for node in block.body]


def _classes(module: str) -> dict[str, ast.ClassDef]:
    return {n.name: n for n in _type_checking_block(module) if isinstance(n, ast.ClassDef)}


def _fields(node: ast.ClassDef) -> list[tuple[str, str]]:
    return [(n.target.id, ast.unparse(n.annotation)) for n in node.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)]


def test_every_law_class_is_declared_with_its_parameters_as_floats():
    declared = _classes("laws.py")
    assert set(declared) == set(laws._CLASSES)
    for name, cls in laws._CLASSES.items():
        assert [b.id for b in declared[name].bases if isinstance(b, ast.Name)] == ["Law"], name
        # Every parameter is a float (Law.__init__ stores float(value)), in the registry's order.
        assert _fields(declared[name]) == [(k, "float") for k in cls._fields], name
        assert all(isinstance(getattr(cls(), k), float) for k in cls._fields), name


#: The JSON schema's type of a report field -> its Python annotation.
_SCHEMA_TYPES = {"number": "float", "integer": "int", "#/$defs/Vec2": "tuple[float, float]", "array": "tuple[float, ...]"}


@pytest.mark.parametrize(("name", "schema_name"), [("BondBroken", "BondBroken"), ("Energy", "EnergyReport")])
def test_the_engine_records_are_declared_with_the_fields_of_its_schema(name, schema_name):
    declared = _fields(_classes("simulation.py")[name])
    runtime = [f.name for f in dataclasses.fields(getattr(simulation, name))]
    assert [k for k, _ in declared] == runtime
    props = OUTPUTS[schema_name]["properties"]
    for key, annotation in declared:
        prop = props[key]
        kind = prop.get("$ref") or prop.get("type")
        if isinstance(kind, list):  # ["number", "null"]: a non-finite float, read as NaN
            (kind,) = [k for k in kind if k != "null"]
        assert _SCHEMA_TYPES[kind] == annotation, key


def test_the_names_imported_on_first_use_are_declared_for_type_checkers():
    declared = {}
    for node in _type_checking_block("__init__.py"):
        assert isinstance(node, ast.ImportFrom)
        for alias in node.names:
            assert alias.asname == alias.name  # an explicit re-export
            declared[alias.name] = node.module if node.module != "grainlink" else f"grainlink.{alias.name}"
    assert declared == grainlink._LAZY


def test_the_test_section_made_by_create_model_is_declared_with_its_fields():
    from typing import get_args

    from grainlink import scenario
    from grainlink.material_settings import TESTS

    declared = _fields(_classes("scenario.py")["TestSection"])
    runtime = scenario.TestSection.model_fields
    assert [k for k, _ in declared] == list(runtime)
    for key, annotation in declared:
        optional = type(None) in get_args(runtime[key].annotation)
        assert annotation.endswith("| None") == optional, key
    assert dict(declared)["kind"] == "Literal[" + ", ".join(repr(t) for t in TESTS) + "]"  # ast.unparse quotes with '.
