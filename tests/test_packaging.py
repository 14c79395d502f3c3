"""The wheel: what it holds (the ParaView plugin, only the models whose terms allow it, LICENSE,
one version, a light default install) and that the plugin runs from its installed place; the
CLI's entry points to it; one clear line when an optional extra is missing."""

from __future__ import annotations

import email
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import fvfviz

ROOT = Path(__file__).resolve().parents[1]
#: heavy packages that only optional features use: never in the default install
OPTIONAL = ("trame", "pymeshlab", "imageio-ffmpeg", "meshio", "matplotlib", "sphinx", "dask",
            "distributed", "bokeh")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """Built from a copy of the files a clone would hold (tracked or not ignored, as they are in
    the working tree): a stale ``build/`` of the checkout (setuptools reuses it) cannot leak
    removed files, e.g. the research models once shipped, into the wheel."""
    pytest.importorskip("setuptools", minversion="77")
    src = tmp_path_factory.mktemp("source")
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                            cwd=ROOT, capture_output=True, timeout=60)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: cannot tell the source files from build products")
    for rel in filter(None, listed.stdout.decode().split("\0")):
        if (ROOT / rel).is_file():  # not deleted in the working tree
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, src / rel)
    out = tmp_path_factory.mktemp("wheel")
    p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                        "--quiet", "-w", str(out), str(src)], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    (whl,) = out.glob("fvfviz-*.whl")
    return whl


def test_wheel_contents_and_metadata(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        (meta_name,) = [n for n in names if n.endswith(".dist-info/METADATA")]
        meta = email.message_from_bytes(z.read(meta_name))
    assert {"fvfviz/paraview_plugin/fvfviz_paraview.py", "fvfviz/paraview_plugin/sitecustomize.py",
            "fvfviz/data/spot.npz", "fvfviz/data/SOURCES.md", "fvfviz/py.typed"} <= names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    # research-use models are fetched on first use, never shipped: spot (CC0) is the only model
    assert {n for n in names if n.endswith(".npz")} == {"fvfviz/data/spot.npz"}
    assert {"fvfviz/data/make.py", "fvfviz/data/registry.py", "fvfviz/_fetch.py"} <= names
    assert not any(n.startswith(("tests/", "gallery/", "filters/")) for n in names)
    assert meta["Version"] == fvfviz.__version__
    assert meta["License-Expression"] == "MIT"
    assert any(c.startswith("Topic :: Scientific/Engineering") for c in meta.get_all("Classifier"))
    default = [r for r in meta.get_all("Requires-Dist") if "extra ==" not in r]
    assert {r.split(">")[0].split("<")[0].strip() for r in default} == {
        "numpy", "scipy", "cholespy", "pyvista", "vtk", "imageio", "tqdm"}
    assert not [r for r in default if r.startswith(OPTIONAL)]
    extras = set(meta.get_all("Provides-Extra"))
    assert {"explore", "video", "mesh", "batch", "gallery", "docs", "test", "dev"} <= extras


def test_plugin_runs_from_the_installed_wheel(wheel: Path, tmp_path: Path) -> None:
    """Unpacked as pip installs it; fvfviz itself made unimportable, as in ParaView's own Python:
    the plugin loads fvfviz from its own place in the wheel and computes an AKVF."""
    pytest.importorskip("vtkmodules")
    with zipfile.ZipFile(wheel) as z:
        z.extractall(tmp_path)
    plugin = tmp_path / "fvfviz" / "paraview_plugin" / "fvfviz_paraview.py"
    code = f"""
import importlib.util, sys
sys.modules["fvfviz"] = None  # no fvfviz on the path: the plugin must find its own
spec = importlib.util.spec_from_file_location("fvfviz_paraview", {str(plugin)!r})
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
import fvfviz
assert fvfviz.__file__.startswith({str(tmp_path)!r}), fvfviz.__file__
from vtkmodules.vtkFiltersSources import vtkSphereSource
s = vtkSphereSource(); s.SetThetaResolution(24); s.SetPhiResolution(24); s.Update()
a = mod.FVFAKVF(); a.SetInputDataObject(s.GetOutput()); a.Update()
out = a.GetOutputDataObject(0)
assert out.GetCellData().GetArray("akvf_0") is not None
print("ok", out.GetNumberOfCells())
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    assert p.stdout.startswith("ok")


def test_cli_plugin_path_and_version() -> None:
    from fvfviz import cli

    path = cli.plugin_path()
    assert path.is_file() and path.name == "fvfviz_paraview.py"
    p = subprocess.run([sys.executable, "-m", "fvfviz.cli", "plugin"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0 and Path(p.stdout.strip()) == path
    p = subprocess.run([sys.executable, "-m", "fvfviz.cli", "--version"], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == f"fvfviz {fvfviz.__version__}"
    # -q and -v also after the subcommand
    args = cli.build_parser().parse_args(["plugin", "-q"])
    assert args.quiet is True and args.verbose is False
    args = cli.build_parser().parse_args(["-v", "plugin"])
    assert args.verbose is True and args.quiet is False


def test_missing_extra_is_one_line(monkeypatch) -> None:
    """Without trame the explorer says which extra to install (and the CLI exits 2 with it)."""
    import builtins

    from fvfviz import cli
    from fvfviz._extras import MissingExtraError

    real_import = builtins.__import__

    def no_trame(name, *args, **kwargs):
        if name.split(".")[0].startswith("trame"):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_trame)
    for m in [m for m in sys.modules if m.split(".")[0].startswith("trame")]:
        monkeypatch.delitem(sys.modules, m)
    from fvfviz.explore import build_app

    with pytest.raises(MissingExtraError, match=r'pip install "fvfviz\[explore\]"'):
        build_app(fvfviz.datasets.vase())
    assert cli.main(["explore", "--port", "0"]) == cli.EXIT_BAD_INPUT


def test_the_filter_registry_agrees_everywhere() -> None:
    """A filter is registered where it is defined (``_accessors.register``); fvfviz's lazy names,
    the pyproject entry points and the API docs must list the same filters."""
    import re

    from fvfviz import _accessors, filters, meshing, render  # noqa: F401  (they register)

    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11

    accessors = dict(_accessors.REGISTERED)
    assert {"fvf_akvf", "fvf_streamlines", "fvf_remesh"} <= set(accessors)
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    entry = project["project"]["entry-points"]["pyvista.accessors"]
    assert set(entry) == set(accessors)
    for name, func in accessors.items():
        assert entry[name] == func.__module__, name
        assert name == f"fvf_{func.__name__}", name
        assert func.__name__ in fvfviz.__all__ and getattr(fvfviz, func.__name__) is func, name
    api = (ROOT / "docs" / "api.rst").read_text()
    documented = set(re.findall(r"\w+", " ".join(re.findall(r":members:([^\n]*(?:\n {13}[^\n]*)*)",
                                                               api))))
    missing = {f.__name__ for f in accessors.values()} - documented
    assert not missing, f"not in docs/api.rst: {sorted(missing)}"
