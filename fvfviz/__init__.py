"""fvfviz: tangent vector fields on triangle meshes as operators, as PyVista filters.

``import fvfviz`` loads only :mod:`fvfviz.core` (numpy/scipy). The PyVista layer
(``mesh.fvf.<filter>``, :func:`plot_field`, ...) is loaded on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

from . import core

__version__ = "0.1.0"
_LAZY: dict[str, str] = {
    name: ".filters"
    for name in ("AKVFQualityWarning", "CoreMesh", "FlowAccuracyWarning", "MeshFixWarning",
                 "TransportQualityWarning", "akvf", "core_mesh", "covariant_derivative", "design",
                 "flow",
                 "gradient", "joint_design", "lie_bracket", "repair", "self_map",
                 "singularities", "symmetrize", "transport")
} | {
    name: ".meshing" for name in ("reconstruct", "remesh", "sample")
} | {
    "batch": ".batching",
} | {
    name: ".render"
    for name in ("animate_flow", "field_plotter", "figure_path", "glyphs", "lic_actor",
                 "plot_field", "plot_panels", "streamlines")
}

__all__ = ["__version__", "core", *sorted(_LAZY)]


#: Submodules loaded on first attribute access (they import pyvista).
_SUBMODULES = ("batching", "cli", "datasets", "explore", "filters", "io", "meshing", "render")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY) | set(_SUBMODULES))


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'fvfviz' has no attribute {name!r}")
