"""fvfviz: tangent vector fields on triangle meshes as operators, as PyVista filters.

``import fvfviz`` loads only :mod:`fvfviz.core` (numpy/scipy). The PyVista layer
(``mesh.fvf_<filter>(...)``, :func:`plot_field`, ...) is loaded on first use, and together with
PyVista: at once if PyVista is already imported, else right after ``import pyvista`` (so the
``fvf_*`` accessors exist before any thread first touches one; PyVista's own lazy entry-point
loading is not thread-safe).
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import logging
import os
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import Any

from . import core

__version__ = "0.1.0"
_LAZY: dict[str, str] = {
    name: ".filters"
    for name in ("AKVFQualityWarning", "CoreMesh", "FlowAccuracyWarning", "MeshFixWarning",
                 "TransportQualityWarning", "akvf", "core_mesh", "covariant_derivative", "design",
                 "flow",
                 "gradient", "hodge", "joint_design", "lie_bracket", "repair", "self_map",
                 "singularities", "symmetrize", "topology", "transport")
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


#: The submodules that register ``fvf_*`` accessors on PyVista's datasets (the values of the
#: ``pyvista.accessors`` entry points).
ACCESSOR_MODULES = ("filters", "meshing", "render")


def _register_accessors() -> None:
    """Import the :data:`ACCESSOR_MODULES` (each registers its accessors as it is imported).

    No lock of its own: Python's per-module import locks serialize concurrent imports, and a
    second lock held across an import could deadlock with them. A failure is left for PyVista's
    entry-point path to report on first use of an accessor (with the import error).
    """
    for name in ACCESSOR_MODULES:
        try:
            importlib.import_module(f".{name}", __name__)
        except Exception:  # reported again, with its cause, on first use
            logging.getLogger(__name__).debug("could not register the accessors of %s", name,
                                              exc_info=True)


class _RegisterAfter(importlib.abc.Loader):
    """The loader of ``pyvista`` while it is first imported: runs the real loader, puts it back
    on the module, then registers fvfviz's accessors."""

    def __init__(self, inner: importlib.abc.Loader) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:  # get_resource_reader, is_package, ...
        return getattr(self._inner, name)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self._inner.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._inner.exec_module(module)
        module.__loader__ = self._inner
        if module.__spec__ is not None:
            module.__spec__.loader = self._inner
        _register_accessors()


class _PyVistaImportHook(importlib.abc.MetaPathFinder):
    """Finds ``pyvista`` through the other finders (once; then removes itself) and wraps its
    loader in :class:`_RegisterAfter`."""

    def find_spec(self, fullname: str, path: Sequence[str] | None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if fullname != "pyvista":
            return None
        with contextlib.suppress(ValueError):
            sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        spec.loader = _RegisterAfter(spec.loader)
        return spec


def _install_registration() -> None:
    """Register the accessors now if PyVista is imported, else right after it is."""
    pv = sys.modules.get("pyvista")
    if pv is not None:
        if not getattr(getattr(pv, "__spec__", None), "_initializing", False):
            _register_accessors()
        return
    if not any(isinstance(f, _PyVistaImportHook) for f in sys.meta_path):
        sys.meta_path.insert(0, _PyVistaImportHook())


def _default_render_window() -> None:
    """With no X display (``DISPLAY`` unset or empty) and no choice made, have VTK render
    through EGL: ``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``, which VTK reads when it
    creates a render window (its X window otherwise prints "bad X server connection" on every
    headless render before falling back). An explicit value, or a display, is left alone.
    Called on ``import fvfviz``, so the CLI, the batch workers (they import fvfviz to run a
    mesh) and library users are covered; it imports nothing.
    """
    if not os.environ.get("DISPLAY") and not os.environ.get("VTK_DEFAULT_OPENGL_WINDOW"):
        os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"  # "" crashes VTK


_default_render_window()
_install_registration()
