"""PyVista dataset accessors (``mesh.fvf_akvf(...)``) that show the filter's own signature and
docstring (in ``help``, IDEs and Jupyter), registered on PolyData and UnstructuredGrid (what
``pyvista.read`` returns for OFF files and volume meshes; the filters use its surface)."""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import pyvista as pv

__all__ = ["REGISTERED", "TARGETS", "register"]

#: dataset types the ``fvf_*`` accessors are registered on
TARGETS: tuple[type, ...] = (pv.PolyData, pv.UnstructuredGrid)
#: every accessor registered so far, ``{"fvf_akvf": filters.akvf, ...}`` (the single list the
#: entry points, ``fvfviz.__all__`` and the API docs are checked against)
REGISTERED: dict[str, Callable[..., Any]] = {}


def accessor_class(func: Callable[..., Any], accessor: str) -> type:
    """A class whose instances, bound to a mesh, call ``func(mesh, ...)``; its ``__call__`` has
    ``func``'s signature without the mesh, and ``func``'s docstring."""
    sig = inspect.signature(func)
    params = list(sig.parameters.values())[1:]

    def __call__(self: Any, *args: Any, **kwargs: Any) -> Any:
        if kwargs.get("inplace") is True and not isinstance(self._mesh, pv.PolyData):
            raise ValueError(f"inplace=True needs a PolyData, this is a {type(self._mesh).__name__}"
                             f" (the filters work on its surface): drop inplace, or call "
                             f"mesh.extract_surface().{accessor}(...).")
        return func(self._mesh, *args, **kwargs)

    __call__.__signature__ = sig.replace(  # type: ignore[attr-defined]
        parameters=[inspect.Parameter("self", inspect.Parameter.POSITIONAL_ONLY), *params])
    __call__.__doc__ = func.__doc__
    __call__.__name__ = func.__name__

    def __init__(self: Any, mesh: pv.DataSet) -> None:
        self._mesh = mesh

    name = f"{func.__name__}_accessor"
    return type(name, (), {"__init__": __init__, "__call__": __call__, "__doc__": func.__doc__,
                           "__qualname__": name, "__module__": func.__module__})


def register(func: Callable[..., Any]) -> Callable[..., Any]:
    """Register ``func`` as the accessor ``fvf_<its name>`` on every dataset type in
    :data:`TARGETS` (usable as a decorator; returns ``func``)."""
    name = f"fvf_{func.__name__}"
    REGISTERED[name] = func
    cls = accessor_class(func, name)
    for target in TARGETS:
        pv.register_dataset_accessor(name, target)(cls)
    return func
