"""Laws as typed objects, made from the engine's schema."""

import json

import pytest

import grainlink as gl
from grainlink import _core, laws


def test_every_engine_law_has_a_python_class_with_the_engine_defaults():
    # The defaults come from the Rust structs (MODEL.md §3-5 values).
    assert laws.LinearElasticBrittle().to_dict() == {
        "type": "linear_elastic_brittle",
        "compressive_stiffness": 200e6,
        "rotational_stiffness": 101.0,
        "shear_stiffness": 4.2e6,
        "tensile_stiffness": 10.8e6,
    }
    assert laws.Paraboloid().tensile_strength == 1500.0
    assert laws.Paraboloid().shear_strength == 900.0
    assert laws.Paraboloid().moment_strength == 2.9
    assert {c.__name__ for c in laws.by_family("contact_law")} == {"ViscousCoulomb", "CundallStrack"}


def test_a_law_round_trips_through_the_engine():
    law = laws.CundallStrack(tangential_stiffness=1e6)
    resolved = json.loads(_core.resolve_config(json.dumps({"contact_law": law.to_dict()})))
    assert laws.from_dict("contact_law", resolved["contact_law"]) == law


def test_a_misspelt_parameter_is_refused_with_a_suggestion():
    with pytest.raises(gl.InputError, match=r"criterion\.tensile_strenght.*did you mean 'tensile_strength'"):
        laws.Paraboloid(tensile_strenght=3.0)


def test_an_unknown_law_type_is_refused_naming_the_known_ones():
    with pytest.raises(gl.InputError, match=r"bond_law\.type: got 'linear_elastic_britle'.*linear_elastic_brittle"):
        laws.from_dict("bond_law", {"type": "linear_elastic_britle"})


def test_a_negative_stiffness_is_refused_by_the_engine():
    with pytest.raises(gl.InputError, match=r"bond_law\.shear_stiffness: got -1"):
        gl.Simulation(gl.Sample.from_arrays([[0, 0]], [0.004]), bond_law=laws.LinearElasticBrittle(shear_stiffness=-1))


def test_a_law_of_the_wrong_family_is_refused():
    with pytest.raises(gl.InputError, match="invalid bond_law"):
        gl.Simulation(gl.Sample.from_arrays([[0, 0]], [0.004]), bond_law=laws.Paraboloid())


def test_the_module_docstring_lists_every_law_of_the_schema():
    # The list of laws in laws.__doc__ is made from the schema, so it names
    # every class of every family with its tag, under its family's heading,
    # and nothing else (a hand-written list once named one law a family).
    doc = laws.__doc__
    listed = {line.split("``")[1] for line in doc.splitlines() if line.startswith("- ``")}
    expected = {c.__name__ for family in laws.FAMILIES for c in laws.by_family(family)}
    assert listed == expected
    assert {"LinearElasticBrittle", "LinearSoftening", "Paraboloid", "LinearSum", "SeparateThresholds",
            "MohrCoulomb", "ViscousCoulomb", "CundallStrack"} <= expected
    for family in laws.FAMILIES:
        heading = doc.index(f"(``{family}``):")
        for c in laws.by_family(family):
            assert doc.index(f"- ``{c.__name__}`` (``{c.type}``)") > heading
