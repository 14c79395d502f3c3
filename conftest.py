"""Collection rules for the whole repository.

With only numpy and scipy installed (as under ParaView's own Python) the core's tests and
doctests must still run: the modules that need the PyVista layer are then not collected.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

HERE = Path(__file__).parent
#: the package modules that need no pyvista: the core (fvfviz/core/) and these
PURE = {"_extras.py", "_progress.py"}
#: test modules and package modules that import pyvista (directly or through fvfviz's filters):
#: every module of the PyVista layer (all of fvfviz/ outside core/, but PURE), and these tests
NEEDS_PYVISTA = [
    *(f"fvfviz/{p.name}" for p in sorted((HERE / "fvfviz").glob("*.py")) if p.name not in PURE),
    "fvfviz/data/make.py",
    "tests/test_akvf.py",
    "tests/test_cli.py",
    "tests/test_datasets.py",
    "tests/test_design.py",
    "tests/test_explorer.py",
    "tests/test_filters.py",
    "tests/test_flows.py",
    "tests/test_frontends.py",
    "tests/test_gallery.py",
    "tests/test_gallery_claims.py",
    "tests/test_packaging.py",
    "tests/test_paraview.py",
    "tests/test_real_meshes.py",
    "tests/test_render.py",
    "tests/test_singularities.py",
    "tests/test_surface.py",
    "tests/test_trace.py",
    "tests/test_transport.py",
]

collect_ignore_glob = [] if importlib.util.find_spec("pyvista") else NEEDS_PYVISTA
