"""Sphinx configuration for the fvfviz documentation (``make docs``)."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE / "sphinxext"))

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
os.environ.setdefault("MPLBACKEND", "Agg")
FIGURES = HERE / "_build" / "gallery_figures"
os.environ["FVFVIZ_FIGURE_DIR"] = str(FIGURES)
# the research-use models are not shipped (fvfviz/data/SOURCES.md): with the project's shared
# meshes beside the checkout, the gallery takes their original files from there (checked by
# SHA-256) instead of downloading them; elsewhere they are fetched into the user cache
_SHARED_MESHES = HERE.parents[1] / "shared" / "meshes"
if _SHARED_MESHES.is_dir():
    os.environ.setdefault("FVFVIZ_DATA_DIR", str(_SHARED_MESHES))

import pyvista  # noqa: E402

pyvista.OFF_SCREEN = True
pyvista.BUILDING_GALLERY = True

from fvf_scraper import FigureDirScraper  # noqa: E402

import fvfviz  # noqa: E402
from fvfviz.ops._docs import rst_page  # noqa: E402

# the Operations page is generated from the operations' specs (not kept in the tree)
(HERE / "operations.rst").write_text(rst_page() + "\n", encoding="utf-8")

project = "fvfviz"
author = "the fvfviz developers"
release = version = fvfviz.__version__
extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
]
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_ivar = True
autodoc_typehints = "description"
# keep the aliases' names in signatures instead of expanding ArrayLike's long union
autodoc_type_aliases = {"ArrayLike": "ArrayLike", "NDArray": "NDArray", "FloatArray": "FloatArray"}
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autosummary_generate = False
exclude_patterns = ["_build", "auto_gallery/*.ipynb", "auto_gallery/*.py.md5"]
html_theme = "alabaster"
html_static_path: list[str] = []
# Math is rendered by a copy of MathJax served with the pages (``make docs`` fetches it from the
# npm registry once), so the built site reads offline; without it, the CDN copy is used.
MATHJAX = HERE / "_build" / "mathjax" / "node_modules" / "mathjax" / "es5" / "tex-svg.js"
if MATHJAX.is_file():
    _static = HERE / "_build" / "mathjax_static"
    _static.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(MATHJAX, _static / "tex-svg.js")
    html_static_path = [str(_static)]
    mathjax_path = "tex-svg.js"
suppress_warnings = ["config.cache"]
nitpicky = False


shutil.rmtree(FIGURES, ignore_errors=True)  # stale PNGs would be collected by the scraper
FIGURES.mkdir(parents=True, exist_ok=True)
sphinx_gallery_conf = {
    "examples_dirs": str(HERE.parent / "gallery"),
    "gallery_dirs": "auto_gallery",
    "filename_pattern": r"/plot_",
    "image_scrapers": (FigureDirScraper(FIGURES),),
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "reset_modules": (),
    # the last expression of a block is not echoed (a screenshot call returns its image)
    "capture_repr": (),
    # the per-example timings are not written into docs/ (they changed the tree on every build)
    "write_computation_times": False,
}
