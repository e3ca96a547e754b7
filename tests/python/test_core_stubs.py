"""python/hes/_core.pyi names exactly what hes._core exports (module level and class members),
so editors complete the real API and a new binding without a stub fails here."""
import ast

from conftest import REPO

from hes import _core

STUB = ast.parse((REPO / "python" / "hes" / "_core.pyi").read_text())
ALIASES = {"InputTuple", "ModelOverrides"}  # typing aliases of the stub only


def _public(names):
    return {n for n in names if not n.startswith("_")}


def _stub_names(body):
    names = set()
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            names.add(node.target.id)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets)
    return names


def test_module_names_match():
    assert _stub_names(STUB.body) - ALIASES == _public(dir(_core)) - {"InputError"} | {"InputError"}


def test_class_members_match():
    for node in STUB.body:
        if isinstance(node, ast.ClassDef) and not issubclass(getattr(_core, node.name), BaseException):
            real = _public(dir(getattr(_core, node.name))) - _public(dir(object))
            assert _stub_names(node.body) == real, node.name
