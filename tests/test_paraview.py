"""The ParaView plugin: inside Debian's ParaView (pvbatch under Xvfb) and in plain VTK."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = ROOT / "filters" / "fvfviz_paraview.py"

PVBATCH_SCRIPT = """
from paraview.simple import *
from paraview import servermanager as sm
LoadPlugin(r"{plugin}", ns=globals())
s = Sphere(ThetaResolution=40, PhiResolution=40)
a = FVFAKVF(Input=s)
a.NumberOfFields = 3
a.NumberOfFunctions = 49
a.NumberOfBasisFields = 40
a.UpdatePipeline()
d = sm.Fetch(a)
names = [d.GetCellData().GetArrayName(i) for i in range(d.GetCellData().GetNumberOfArrays())]
assert {{"akvf_0", "akvf_1", "akvf_2"}} <= set(names), names
res = d.GetFieldData().GetArray("akvf_residuals")
assert res.GetValue(0) < 0.05, res.GetValue(0)
c = Calculator(Input=a)
c.ResultArrayName = "x"
c.Function = "coordsX"
fl = FVFFlow(Input=c)
fl.Function = ["POINTS", "x"]
fl.VectorField = ["CELLS", "akvf_0"]
fl.Time = 0.5
fl.UpdatePipeline()
assert sm.Fetch(fl).GetPointData().GetArray("fvf_flow") is not None
br = FVFLieBracket(Input=a)
br.FieldA = ["CELLS", "akvf_0"]
br.FieldB = ["CELLS", "akvf_1"]
br.UpdatePipeline()
assert sm.Fetch(br).GetCellData().GetArray("lie_bracket") is not None
cd = FVFCovariantDerivative(Input=a)
cd.FieldA = ["CELLS", "akvf_0"]
cd.FieldB = ["CELLS", "akvf_1"]
cd.UpdatePipeline()
assert sm.Fetch(cd).GetCellData().GetArray("covariant_derivative") is not None
sy = FVFSymmetrize(Input=c)
sy.Function = ["POINTS", "x"]
sy.VectorField = ["CELLS", "akvf_0"]
sy.KernelTolerance = 0.05
sy.UpdatePipeline()
assert sm.Fetch(sy).GetPointData().GetArray("symmetrized") is not None
de = FVFDesign(Input=s)
de.ConstraintCells = "10"
de.ConstraintDirections = "0 0 1"
de.UpdatePipeline()
assert sm.Fetch(de).GetCellData().GetArray("design") is not None
st = FVFSurfaceStreamlines(Input=a)
st.VectorField = ["CELLS", "akvf_0"]
st.NumberOfSeeds = 30
st.UpdatePipeline()
assert sm.Fetch(st).GetNumberOfLines() > 0
v = GetActiveViewOrCreate("RenderView")
v.ViewSize = [400, 300]
disp = Show(a, v)
ColorBy(disp, ("CELLS", "akvf_0", "Magnitude"))
Show(st, v)
Render(v)
SaveScreenshot(r"{png}", v, ImageResolution=[400, 300])
print("PVBATCH-OK")
"""


@pytest.mark.skipif(shutil.which("pvbatch") is None or shutil.which("xvfb-run") is None,
                    reason="Debian's ParaView (pvbatch) and xvfb-run are not installed; "
                           ".ci/run installs them")
def test_plugin_in_pvbatch(tmp_path) -> None:
    import imageio.v3 as iio

    script = tmp_path / "pv.py"
    png = tmp_path / "pv.png"
    script.write_text(PVBATCH_SCRIPT.format(plugin=PLUGIN, png=png))
    env = dict(os.environ, PYTHONPATH=str(PLUGIN.parent))  # sitecustomize.py: getargspec
    env.pop("VIRTUAL_ENV", None)
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24 -nolisten tcp", "pvbatch", str(script)]
    for _ in range(2):  # Xvfb can lose a start-up race on a loaded machine: retry that only
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env,
                           cwd=tmp_path)
        if "bad X server connection" not in p.stderr:
            break
    assert "PVBATCH-OK" in p.stdout, (p.stdout[-2000:], p.stderr[-4000:])
    img = np.asarray(iio.imread(png), dtype=float)
    assert img.std() > 10  # not blank
    # the sphere covers the centre of the view with colours other than the background
    centre = img[120:180, 170:230, :3].reshape(-1, 3)
    background = img[5, 5, :3]
    assert np.abs(centre - background).sum(axis=1).mean() > 30


def _load_plugin():
    spec = importlib.util.spec_from_file_location("fvfviz_paraview", PLUGIN)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_plugin_in_plain_vtk() -> None:
    import pyvista as pv
    from vtkmodules.vtkCommonDataModel import vtkDataObject

    mod = _load_plugin()
    sphere = pv.Sphere(theta_resolution=30, phi_resolution=30)
    alg = mod.FVFAKVF()
    alg.SetNumberOfFields(2)
    alg.SetNumberOfFunctions(49)
    alg.SetNumberOfBasisFields(40)
    alg.SetInputDataObject(sphere)
    alg.Update()
    out = pv.wrap(alg.GetOutputDataObject(0))
    assert "akvf_1" in out.cell_data and np.isfinite(out["akvf_0"]).all()
    lines = mod.FVFStreamlines()
    lines.SetInputDataObject(out)
    lines.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "akvf_0")
    lines.SetNumberOfSeeds(10)
    lines.Update()
    assert pv.wrap(lines.GetOutputDataObject(0)).n_lines > 0


def test_plugin_covariant_derivative_and_symmetrize() -> None:
    """Truths on the sphere: for the rotation R about z, ∇_R R is the centripetal acceleration
    -(x, y, 0) projected on the tangent plane; symmetrizing f = x + z under R gives z (the part
    the rotation leaves unchanged)."""
    import pyvista as pv
    from vtkmodules.vtkCommonDataModel import vtkDataObject

    mod = _load_plugin()
    s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    c = np.asarray(s.cell_centers().points)
    s.cell_data["R"] = np.cross([0.0, 0.0, 1.0], c)
    s.point_data["f"] = s.points[:, 0] + s.points[:, 2]
    cd = mod.FVFCovariantDerivative()
    cd.SetNumberOfFunctions(64)
    cd.SetNumberOfBasisFields(60)
    cd.SetInputDataObject(s)
    cd.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "R")
    cd.SetInputArrayToProcess(1, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "R")
    cd.Update()
    out = pv.wrap(cd.GetOutputDataObject(0))
    n = c / np.linalg.norm(c, axis=1, keepdims=True)
    inward = -c * [1.0, 1.0, 0.0]
    want = inward - np.einsum("ij,ij->i", inward, n)[:, None] * n  # its tangential part
    got = np.asarray(out["covariant_derivative"])
    cosv = np.sum(got * want) / (np.linalg.norm(got) * np.linalg.norm(want))
    assert cosv > 0.9, cosv
    sym = mod.FVFSymmetrize()
    sym.SetNumberOfFunctions(49)
    sym.SetInputDataObject(s)
    sym.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_POINTS, "f")
    sym.SetInputArrayToProcess(1, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "R")
    sym.Update()
    res = pv.wrap(sym.GetOutputDataObject(0))  # the merged surface: compare on its own points
    g = np.asarray(res["symmetrized"])
    z = np.asarray(res.points[:, 2])
    assert np.linalg.norm(g - z) < 0.05 * np.linalg.norm(z)
