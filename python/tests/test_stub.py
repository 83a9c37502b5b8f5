"""The type stub ``_core.pyi`` against the compiled extension it describes.

The stub is written by hand from the binding (python/src/lib.rs); these tests
keep it from going stale: every name the extension exports is in the stub and
nothing else, every function and method has the binding's parameters (names,
order, defaults), and the getters are properties. Expected values come from
the extension itself, by introspection (``dir``, ``vars``, ``inspect.signature``
of PyO3's text signatures)."""

import ast
import builtins
import inspect
from pathlib import Path

import pytest

from grainlink import _core

STUB = Path(__file__).resolve().parents[1] / "grainlink" / "_core.pyi"
#: What every extension module carries, not the binding's exports.
MODULE_DUNDERS = {"__all__", "__doc__", "__file__", "__loader__", "__name__", "__package__", "__spec__"}
#: What every PyO3 class carries (its constructor is ``__init__`` in the stub).
CLASS_DUNDERS = {"__doc__", "__module__", "__new__"}


def _stub() -> ast.Module:
    return ast.parse(STUB.read_text(), filename=str(STUB))


def _name(node: ast.AST) -> str:
    if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
        return node.name
    if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
        return node.target.id
    if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
        return node.targets[0].id
    return ""


def _stub_names(body: list[ast.stmt]) -> dict[str, ast.stmt]:
    """Names a body declares, without the stub's private aliases (``_F64``...)."""
    names = {}
    for node in body:
        name = _name(node)
        if name and (not name.startswith("_") or name == "__version__" or name == "__init__"):
            names[name] = node
    return names


def _stub_class(name: str) -> ast.ClassDef:
    node = _stub_names(_stub().body)[name]
    assert isinstance(node, ast.ClassDef)
    return node


def _params(fn: ast.FunctionDef, drop_self: bool) -> list[tuple[str, object]]:
    """(name, default) of each parameter, ``inspect.Parameter.empty`` without one."""
    args = fn.args
    assert not (args.vararg or args.kwarg or args.kwonlyargs), f"{fn.name}: the binding has no *args, **kwargs or keyword-only parameters"
    positional = [*args.posonlyargs, *args.args]
    defaults = [inspect.Parameter.empty] * (len(positional) - len(args.defaults)) + [ast.literal_eval(d) for d in args.defaults]
    out = [(a.arg, d) for a, d in zip(positional, defaults)]
    return out[1:] if drop_self else out


def _runtime_params(obj: object) -> list[tuple[str, object]]:
    sig = inspect.signature(obj)  # type: ignore[arg-type]
    return [(p.name, p.default) for p in sig.parameters.values() if p.name != "self"]


def test_the_stub_names_exactly_what_the_extension_exports():
    exported = set(dir(_core)) - MODULE_DUNDERS
    assert set(_stub_names(_stub().body)) == exported


def test_the_stub_declares_every_attribute_of_each_class_and_no_other():
    for name in ("Engine",):
        cls = getattr(_core, name)
        declared = set(_stub_names(_stub_class(name).body)) - {"__init__"}
        assert declared == set(vars(cls)) - CLASS_DUNDERS, name


def test_the_exceptions_derive_from_the_builtin_errors_the_stub_names():
    for name in ("InputError", "SimulationError"):
        node = _stub_class(name)
        (base,) = node.bases
        assert isinstance(base, ast.Name)
        assert getattr(_core, name).__bases__ == (getattr(builtins, base.id),), name


@pytest.mark.parametrize("name", sorted(n for n in dir(_core) if inspect.isbuiltin(getattr(_core, n))))
def test_each_function_has_the_binding_parameters_and_defaults(name):
    node = _stub_names(_stub().body)[name]
    assert isinstance(node, ast.FunctionDef), name
    assert _params(node, drop_self=False) == _runtime_params(getattr(_core, name))


def test_each_method_has_the_binding_parameters_and_defaults_and_getters_are_properties():
    stub = _stub_names(_stub_class("Engine").body)
    # The constructor: PyO3 puts its text signature on the class.
    assert _params(stub["__init__"], drop_self=True) == _runtime_params(_core.Engine)
    for name, attr in vars(_core.Engine).items():
        if name in CLASS_DUNDERS:
            continue
        node = stub[name]
        assert isinstance(node, ast.FunctionDef), name
        decorators = {d.id for d in node.decorator_list if isinstance(d, ast.Name)}
        if inspect.isgetsetdescriptor(attr):
            assert decorators == {"property"} and _params(node, drop_self=True) == [], name
        elif isinstance(attr, staticmethod):
            assert decorators == {"staticmethod"}, name
            assert _params(node, drop_self=False) == _runtime_params(getattr(_core.Engine, name)), name
        else:
            assert decorators == set(), name
            assert _params(node, drop_self=True) == _runtime_params(attr), name


def test_the_package_ships_the_stub_and_its_typed_marker():
    # PEP 561: py.typed beside the package tells type checkers to read its
    # annotations and the stub; maturin puts both in the wheel (test_wheel.py).
    assert (STUB.parent / "py.typed").is_file()
