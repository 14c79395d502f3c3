"""fvfviz.core stays numpy/scipy only (ParaView's Python runs it)."""

from __future__ import annotations

import subprocess
import sys

import pytest


def test_core_does_not_import_pyvista_or_vtk() -> None:
    code = ("import sys, fvfviz, fvfviz.core\n"
            "top = {m.split('.')[0] for m in sys.modules}\n"
            "bad = top & {'pyvista', 'vtk', 'vtkmodules'}\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True)


_THREADS = """
import sys, threading
if sys.argv[1] == "fvfviz-first":
    import fvfviz
    import pyvista as pv
else:
    import pyvista as pv
    import fvfviz
mesh = pv.Sphere()
n = 6
barrier = threading.Barrier(n)
errors = []
def touch():
    barrier.wait()
    try:
        mesh.fvf_repair
        mesh.fvf_akvf
    except Exception as exc:
        errors.append(f"{type(exc).__name__}: {exc}")
threads = [threading.Thread(target=touch) for _ in range(n)]
for t in threads:
    t.start()
for t in threads:
    t.join()
assert not errors, errors
"""


@pytest.mark.parametrize("order", ["fvfviz-first", "pyvista-first"])
def test_accessors_exist_before_threads_first_touch_them(order: str) -> None:
    """Issue 29: with the accessors left to PyVista's lazy entry points, 3 of 4 threads touching
    ``mesh.fvf_repair`` at once got AttributeError (or KeyError): its loader flags the entry
    points as read before reading them, and each thread deletes the pending name."""
    pytest.importorskip("pyvista")
    proc = subprocess.run([sys.executable, "-c", _THREADS, order], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_accessor_modules_are_the_entry_points() -> None:
    """``fvfviz.ACCESSOR_MODULES`` (registered with PyVista) are the modules the
    ``pyvista.accessors`` entry points name."""
    from pathlib import Path

    import tomllib

    import fvfviz

    project = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    entry = project["project"]["entry-points"]["pyvista.accessors"]
    assert set(entry.values()) == {f"fvfviz.{m}" for m in fvfviz.ACCESSOR_MODULES}
