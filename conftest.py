"""Collection rules for the whole repository.

With only numpy and scipy installed (as under ParaView's own Python) the core's tests and
doctests must still run: the modules that need the PyVista layer are then not collected.
"""

from __future__ import annotations

import importlib.util

#: test modules and package modules that import pyvista (directly or through fvfviz's filters)
NEEDS_PYVISTA = [
    *(f"fvfviz/{m}.py" for m in ("__init__", "_bridge", "cli", "datasets", "explore", "filters",
                                 "io", "render")),
    "fvfviz/data/make.py",
    "tests/test_applications.py",
    "tests/test_cli.py",
    "tests/test_datasets.py",
    "tests/test_explorer.py",
    "tests/test_filters.py",
    "tests/test_gallery.py",
    "tests/test_packaging.py",
    "tests/test_paraview.py",
    "tests/test_real_meshes.py",
    "tests/test_render.py",
]

collect_ignore_glob = [] if importlib.util.find_spec("pyvista") else NEEDS_PYVISTA
