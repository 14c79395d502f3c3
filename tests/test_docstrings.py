"""Every public function and method is documented numpydoc-style: a summary, and a Parameters
section naming each of its parameters (so ``help()``, IDEs and the API docs tell what to pass)."""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import re
from collections.abc import Iterator
from typing import Any

import pytest

import fvfviz.core

CORE = [f"fvfviz.core.{name}" for name in fvfviz.core.__all__
        if inspect.ismodule(getattr(fvfviz.core, name))]
LAYER = ["fvfviz.filters", "fvfviz.render", "fvfviz.meshing", "fvfviz.io", "fvfviz.datasets",
         "fvfviz.explore", "fvfviz.batching"]
MODULES = CORE + (LAYER if importlib.util.find_spec("pyvista") else [])


def _public(module: str) -> Iterator[tuple[str, Any]]:
    """(qualified name, function) for every function, class method and public method in
    ``module.__all__`` (each object once)."""
    mod = importlib.import_module(module)
    for name in getattr(mod, "__all__", []):
        obj = getattr(mod, name)
        if inspect.isfunction(obj):
            yield f"{module}.{name}", obj
        elif inspect.isclass(obj) and obj.__module__ == module:
            for attr, member in vars(obj).items():
                func = getattr(member, "__func__", member)
                if inspect.isfunction(func) and not attr.startswith("_"):
                    yield f"{module}.{name}.{attr}", func


def _documented(doc: str) -> set[str]:
    """Parameter names listed in the docstring's Parameters section."""
    m = re.search(r"^Parameters\n-+\n(.*?)(?=^\w[\w ]*\n-+\n|\Z)", doc, flags=re.M | re.S)
    if not m:
        return set()
    names: set[str] = set()
    for line in m.group(1).splitlines():
        if line and not line[0].isspace():
            head = line.split(" : ")[0]
            names |= {n.strip().lstrip("*") for n in head.split(",")}
    return names


FUNCTIONS = sorted({qn: f for module in MODULES for qn, f in _public(module)}.items())


@pytest.mark.parametrize(("qualname", "func"), FUNCTIONS, ids=[q for q, _ in FUNCTIONS])
def test_public_function_documents_every_parameter(qualname: str, func: Any) -> None:
    doc = inspect.getdoc(func) or ""
    assert doc.strip(), f"{qualname} has no docstring"
    params = [p for p in inspect.signature(func).parameters if p not in ("self", "cls")]
    if params:
        missing = [p for p in params if p not in _documented(doc)]
        assert not missing, f"{qualname}: Parameters section lacks {missing}"


def test_the_check_sees_the_public_api() -> None:
    """The walk finds the functions it must (a broken walk would pass every test above)."""
    names = {q for q, _ in FUNCTIONS}
    assert {"fvfviz.core.algebra.akvf", "fvfviz.core.space.FVFSpace.build",
            "fvfviz.core.lb_basis.LBBasis.project"} <= names
    assert len(names) > 100
