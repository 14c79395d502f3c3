"""fvfviz.core stays numpy/scipy only (ParaView's Python runs it)."""

from __future__ import annotations

import subprocess
import sys


def test_core_does_not_import_pyvista_or_vtk() -> None:
    code = ("import sys, fvfviz, fvfviz.core\n"
            "top = {m.split('.')[0] for m in sys.modules}\n"
            "bad = top & {'pyvista', 'vtk', 'vtkmodules'}\n"
            "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True)
