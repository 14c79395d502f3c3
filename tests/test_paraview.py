"""The ParaView plugin: inside Debian's ParaView (pvbatch under Xvfb) and in plain VTK."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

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
assert "Killing" in a.SMProxy.GetDocumentation().GetShortHelp()  # the filter's description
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
assert d.GetNumberOfPoints() == sm.Fetch(s).GetNumberOfPoints()  # the input's own points
sm_ = FVFSelfMap(Input=s)
sm_.Direction = [0.0, 0.0, 1.0]
sm_.NumberOfFunctions = 36
sm_.UpdatePipeline()
assert sm.Fetch(sm_).GetPointData().GetArray("self_map") is not None
rp = FVFRepair(Input=s)
rp.UpdatePipeline()
assert sm.Fetch(rp).GetNumberOfCells() == sm.Fetch(s).GetNumberOfCells()
fa = FVFFlow(Input=c)
fa.Function = ["POINTS", "x"]
fa.VectorField = ["CELLS", "akvf_0"]
fa.UseAnimationTime = 1
fa.EndTime = 2.0
fa.UpdatePipeline(1.5)
assert abs(sm.Fetch(fa).GetFieldData().GetArray("fvf_flow_time").GetValue(0) - 1.5) < 1e-9
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as sddp
info = fa.GetClientSideObject().GetOutputInformation(0)  # the times offered to the animation
assert info.Get(sddp.TIME_RANGE(), 1) == 2.0, info.Get(sddp.TIME_RANGE(), 1)
g = FVFGradient(Input=c)
g.Function = ["POINTS", "x"]
ci = GenerateIds(Input=g)  # each point to itself: the identity correspondence
ci.PointIdsArrayName = "corr"
tr = FVFTransport(Input=ci, Target=s)
tr.VectorField = ["CELLS", "gradient"]
tr.Correspondence = ["POINTS", "corr"]
tr.Method = "differential"
tr.UpdatePipeline()
assert sm.Fetch(tr).GetCellData().GetArray("transported") is not None
jd = FVFJointDesign(Input=ci, Target=s)
jd.Correspondence = ["POINTS", "corr"]
jd.ConstraintCells = "10"
jd.ConstraintDirections = "0 0 1"
jd.NumberOfFunctions = 40
jd.NumberOfBasisFields = 40
jd.UpdatePipeline()
for port in (0, 1):  # the input and the Target, each with its field
    assert sm.Fetch(jd, idx=port).GetCellData().GetArray("design") is not None
sg = FVFSingularities(Input=a)
sg.VectorField = ["CELLS", "akvf_0"]
sg.UpdatePipeline()
assert sm.Fetch(sg).GetFieldData().GetArray("singularity_index_total").GetValue(0) == 2
kb = FVFAKVF(Input=s)
kb.Method = "killing_energy"
kb.UpdatePipeline()
assert sm.Fetch(kb).GetCellData().GetArray("akvf_0") is not None
# the filters' arrays (compared in the venv) and refusals, on a mesh whose field V lies outside
# the basis' span
import numpy as np
from vtkmodules.util.numpy_support import vtk_to_numpy
bumpy = XMLPolyDataReader(FileName=[r"{mesh}"])
got = {{}}
for key, proxy, props, name in [
        ("flow", FVFFlow, dict(Function=["POINTS", "f"], VectorField=["CELLS", "V"],
                               Method="spectral", Time=0.7, NumberOfFunctions={nf}), "fvf_flow"),
        ("symmetrize", FVFSymmetrize, dict(Function=["POINTS", "f"], VectorField=["CELLS", "V"],
                                           KernelTolerance=0.05, NumberOfFunctions={nf}),
         "symmetrized"),
        ("lie_bracket", FVFLieBracket, dict(FieldA=["CELLS", "V"], FieldB=["CELLS", "W"],
                                            NumberOfFunctions={nf}, NumberOfBasisFields={nd}),
         "lie_bracket")]:
    f = proxy(Input=bumpy, **props)
    f.UpdatePipeline()
    out = sm.Fetch(f)
    data = out.GetPointData() if key != "lie_bracket" else out.GetCellData()
    got[key] = vtk_to_numpy(data.GetArray(name))
np.savez(r"{arrays}", **got)
from paraview.modules.vtkRemotingServerManager import vtkSMOrderedPropertyIterator
it = vtkSMOrderedPropertyIterator()
it.SetProxy(FVFAKVF(Input=s).SMProxy)
it.Begin()
order = []
while not it.IsAtEnd():
    order.append(it.GetKey())
    it.Next()
assert order[-5:] == [  # the GUI's order: the filter's own options, then the basis
    "NumberOfFields", "Method", "NumberOfFunctions", "NumberOfBasisFields", "Basis"], order
bad = FVFAKVF(Input=bumpy, NumberOfFields=31, NumberOfFunctions={nf}, NumberOfBasisFields={nd})
bad.UpdatePipeline()  # the operation's ValueError, reported by ParaView (stderr)
assert sm.Fetch(bad).GetCellData().GetArray("akvf_0") is None
v = GetActiveViewOrCreate("RenderView")
v.ViewSize = [400, 300]
disp = Show(a, v)
ColorBy(disp, ("CELLS", "akvf_0", "Magnitude"))
Show(st, v)
Render(v)
SaveScreenshot(r"{png}", v, ImageResolution=[400, 300])
print("PVBATCH-OK")
"""


#: ParaView runs Debian's numpy 1.24 / scipy 1.10 (their own BLAS and ARPACK builds), so its
#: results agree with the venv's to round-off, not bit for bit: measured 5e-15 (spectral flow),
#: 3e-14 (symmetrize), 4e-7 (Lie bracket: the fit of the commutator on the N_D basis fields
#: amplifies the round-off). Within one Python (the other tests) the plugin is the filters to
#: 1e-10; the old plugin's projection of V on the basis was 4e-2 and 0.19 away.
PVBATCH_RTOL = {"flow": 1e-10, "symmetrize": 1e-10, "lie_bracket": 1e-5}


@pytest.mark.skipif(shutil.which("pvbatch") is None or shutil.which("xvfb-run") is None,
                    reason="Debian's ParaView (pvbatch) and xvfb-run are not installed; "
                           ".ci/run installs them")
def test_plugin_in_pvbatch(tmp_path) -> None:
    """Every filter runs in Debian's ParaView (its own Python, numpy and scipy, no pyvista); the
    spectral flow, symmetrize and Lie bracket of a field outside the basis' span are the PyVista
    filters' (computed here in the venv), and n_fields > N_D is the filters' ValueError."""
    import imageio.v3 as iio

    import fvfviz

    script = tmp_path / "pv.py"
    png = tmp_path / "pv.png"
    mesh, arrays = _bumpy_icosphere(), tmp_path / "arrays.npz"
    mesh.save(tmp_path / "bumpy.vtp")
    script.write_text(PVBATCH_SCRIPT.format(plugin=PLUGIN, png=png, mesh=tmp_path / "bumpy.vtp",
                                            arrays=arrays, nf=NF, nd=ND))
    env = dict(os.environ, PYTHONPATH=str(PLUGIN.parent))  # sitecustomize.py: getargspec
    env.pop("VIRTUAL_ENV", None)
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x1024x24 -nolisten tcp", "pvbatch", str(script)]
    for _ in range(3):  # Xvfb can lose a start-up race on a loaded machine, and Debian's
        # pvbatch 5.11 once aborted (SIGABRT) in a fresh clone (not in 4 other runs, nor alone):
        # retry those two only
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env,
                           cwd=tmp_path)
        aborted = "PVBATCH-OK" not in p.stdout and "Signal: SIGABRT" in p.stderr
        if "bad X server connection" not in p.stderr and not aborted:
            break
    assert "PVBATCH-OK" in p.stdout, (p.stdout[-2000:], p.stderr[-4000:])
    with pytest.raises(ValueError) as exc:
        fvfviz.akvf(mesh, 31, n_functions=NF, n_basis_fields=ND)
    assert f"ValueError: {exc.value}" in p.stderr, p.stderr[-4000:]
    got = np.load(arrays)
    for key, ref in (
            ("flow", fvfviz.flow(mesh, "f", 0.7, field="V", method="spectral",
                                 n_functions=NF)["fvf_flow"]),
            ("symmetrize", fvfviz.symmetrize(mesh, "f", field="V", tol=0.05,
                                             n_functions=NF)["symmetrized"]),
            ("lie_bracket", fvfviz.lie_bracket(mesh, "V", "W", n_functions=NF,
                                               n_basis_fields=ND)["lie_bracket"])):
        err = np.linalg.norm(got[key] - ref) / np.linalg.norm(ref)
        assert err < PVBATCH_RTOL[key], (key, err)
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


def _seamed_vase():
    """The vase with a seam: the faces on one side use duplicates of the seam's points (as a
    texture seam does), so its points outnumber the surface's vertices."""
    import pyvista as pv

    from fvfviz import datasets

    vase = datasets.vase()
    pts, faces = np.asarray(vase.points), vase.regular_faces.copy()
    side = vase.cell_centers().points[:, 1] > 0  # faces with y > 0
    seam = np.unique(faces[side])
    dup = {int(p): pts.shape[0] + k for k, p in enumerate(seam)}
    faces[side] = np.vectorize(dup.get)(faces[side])
    return pv.PolyData.from_regular_faces(np.vstack([pts, pts[seam]]), faces)


def test_plugin_results_on_the_input_points_and_cells_of_any_dataset() -> None:
    """A seamed vase (duplicate points): the output keeps its points and cells and the AKVF on
    them is the rotation about the axis (its Killing field); an UnstructuredGrid input gives its
    surface; progress reaches 1 through several steps."""
    import pyvista as pv

    mod = _load_plugin()
    mesh = _seamed_vase()
    alg = mod.FVFAKVF()
    alg.SetNumberOfFunctions(60)
    alg.SetNumberOfBasisFields(60)
    seen: list[float] = []
    alg.AddObserver("ProgressEvent", lambda o, e: seen.append(o.GetProgress()))
    alg.SetInputDataObject(mesh)
    alg.Update()
    out = pv.wrap(alg.GetOutputDataObject(0))
    assert (out.n_points, out.n_cells) == (mesh.n_points, mesh.n_cells)
    V = np.asarray(out["akvf_0"])
    c = np.asarray(mesh.cell_centers().points)
    K = np.cross([0.0, 0.0, 1.0], c)
    cos = np.einsum("ij,ij->i", V, K) / (np.linalg.norm(V, axis=1) * np.linalg.norm(K, axis=1))
    assert np.abs(cos).mean() > 0.99
    assert seen[-1] == 1.0 and len(set(seen)) >= 3 and seen == sorted(seen), seen
    grid = pv.Sphere(theta_resolution=24, phi_resolution=24).cast_to_unstructured_grid()
    alg2 = mod.FVFAKVF()
    alg2.SetNumberOfFunctions(36)
    alg2.SetNumberOfBasisFields(30)
    alg2.SetInputDataObject(grid)
    alg2.Update()
    surf = pv.wrap(alg2.GetOutputDataObject(0))
    assert isinstance(surf, pv.PolyData) and "akvf_0" in surf.cell_data


def test_plugin_flow_follows_the_animation_time() -> None:
    """On the unit sphere the flow of f = x along the rotation about z for t = π/2 is -y (to the
    discretization, 0.05); with Use Animation Time the filter offers times 0..End Time and
    flows for the time asked of the pipeline, the same as Time = that value."""
    import pyvista as pv
    from vtkmodules.vtkCommonDataModel import vtkDataObject
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as sddp

    mod = _load_plugin()
    s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    s.cell_data["R"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    s.point_data["x"] = s.points[:, 0] / 0.5
    fl = mod.FVFFlow()
    fl.SetInputDataObject(s)
    fl.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_POINTS, "x")
    fl.SetInputArrayToProcess(1, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "R")
    fl.SetMethod("trace")  # (auto would first build an LB basis of N_f = 100)
    fl.SetUseAnimationTime(1)
    fl.SetEndTime(4.0)
    fl.UpdateInformation()
    info = fl.GetOutputInformation(0)
    steps = [info.Get(sddp.TIME_STEPS(), i) for i in range(info.Length(sddp.TIME_STEPS()))]
    assert steps[0] == 0.0 and steps[-1] == 4.0
    fl.UpdateTimeStep(np.pi / 2)
    out = pv.wrap(fl.GetOutputDataObject(0))
    assert abs(out.field_data["fvf_flow_time"][0] - np.pi / 2) < 1e-12
    got = np.asarray(out["fvf_flow"])
    assert np.abs(got + s.points[:, 1] / 0.5).max() < 0.05
    fixed = mod.FVFFlow()
    fixed.SetInputDataObject(s)
    fixed.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_POINTS, "x")
    fixed.SetInputArrayToProcess(1, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "R")
    fixed.SetTime(np.pi / 2)
    fixed.SetMethod("trace")
    fixed.Update()
    assert np.allclose(pv.wrap(fixed.GetOutputDataObject(0))["fvf_flow"], got)


def test_plugin_self_map_repair_and_design_zeros() -> None:
    """Self Map of the mirror z = 0 on a sphere sends each point to the point at its mirror
    image; Repair of a triangle soup (no shared vertices) gives the closed sphere (χ = 2);
    Design with a zero point makes the field vanish there."""
    import pyvista as pv

    from fvfviz.core import validate_mesh

    mod = _load_plugin()
    s = pv.Sphere(theta_resolution=30, phi_resolution=30)
    sm = mod.FVFSelfMap()
    sm.SetNumberOfFunctions(36)
    sm.SetDirection(0.0, 0.0, 1.0)
    sm.SetInputDataObject(s)
    sm.Update()
    out = pv.wrap(sm.GetOutputDataObject(0))
    p = np.asarray(s.points)
    img = p * [1.0, 1.0, -1.0]
    assert np.linalg.norm(p[out["self_map"]] - img, axis=1).max() < 1e-6
    assert out.field_data["self_map_mean_distance"][0] < 0.01
    f = s.regular_faces
    soup = pv.PolyData.from_regular_faces(p[f].reshape(-1, 3), np.arange(f.size).reshape(-1, 3))
    rp = mod.FVFRepair()
    rp.SetMergeTolerance(1e-6)
    rp.SetInputDataObject(soup)
    rp.Update()
    rep = pv.wrap(rp.GetOutputDataObject(0))
    tri = validate_mesh(np.asarray(rep.points, float), rep.regular_faces)
    assert tri.is_closed and tri.n_vertices - tri.n_edges + tri.n_faces == 2
    assert rep.n_points == s.n_points and "fvf_input_point" in rep.point_data
    de = mod.FVFDesign()
    de.SetNumberOfFunctions(49)
    de.SetNumberOfBasisFields(40)
    de.SetConstraintCells("10")
    de.SetConstraintDirections("0 0 1")
    de.SetZeroPoints("200")
    de.SetInputDataObject(s)
    de.Update()
    D = np.asarray(pv.wrap(de.GetOutputDataObject(0))["design"])
    around = np.flatnonzero((f == 200).any(axis=1))
    norm = np.linalg.norm(D, axis=1)
    assert norm[around].max() < 0.2 * np.median(norm)


def test_plugin_transport_gradient_and_singularities() -> None:
    """Transport to a rotated copy whose points are renumbered (an exact isometry): the result is
    the rotated field on the copy's own cells (differential: to round-off of the face normals;
    functional: cos > 0.95 with the truncated bases). Gradient of z is the tangent part of ẑ;
    the rotation about z has two singular points, indices summing to 2."""
    import pyvista as pv
    from vtkmodules.vtkCommonDataModel import vtkDataObject

    from fvfviz.core import shapes

    mod = _load_plugin()
    s = pv.Sphere(theta_resolution=30, phi_resolution=30)
    p, f = np.asarray(s.points), s.regular_faces
    s.point_data["z"] = p[:, 2]
    R = shapes.random_rotation(3)
    perm = np.random.default_rng(0).permutation(len(p))  # target point k = source point perm[k]
    inv = np.argsort(perm)
    tgt = pv.PolyData.from_regular_faces(p[perm] @ R.T, inv[f])
    gr = mod.FVFGradient()
    gr.SetInputDataObject(s)
    gr.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_POINTS, "z")
    gr.Update()
    src = pv.wrap(gr.GetOutputDataObject(0))
    G = np.asarray(src["gradient"])
    c = np.asarray(s.cell_centers().points)
    n = c / np.linalg.norm(c, axis=1, keepdims=True)
    ez = np.tile([0.0, 0.0, 1.0], (len(c), 1))
    want = ez - np.einsum("ij,ij->i", ez, n)[:, None] * n
    assert np.sum(G * want) / (np.linalg.norm(G) * np.linalg.norm(want)) > 0.99
    src.point_data["corr"] = inv.astype(float)  # source point i goes to target point inv[i]
    for method, floor in ((2, 0.999), (0, 0.95)):  # differential, pushforward
        tr = mod.FVFTransport()
        tr.SetMethod(method)
        tr.SetNumberOfFunctions(64)
        tr.SetNumberOfBasisFields(60)
        tr.SetInputDataObject(0, src)
        tr.SetInputDataObject(1, tgt)
        tr.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "gradient")
        tr.SetInputArrayToProcess(1, 0, 0, vtkDataObject.FIELD_ASSOCIATION_POINTS, "corr")
        tr.Update()
        out = pv.wrap(tr.GetOutputDataObject(0))
        assert (out.n_points, out.n_cells) == (tgt.n_points, tgt.n_cells)
        W = np.asarray(out["transported"])
        exp = G @ R.T  # cell k of the target is cell k of the source, rotated
        cos = np.sum(W * exp) / (np.linalg.norm(W) * np.linalg.norm(exp))
        assert cos > floor, (method, cos)
    s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], c)
    sg = mod.FVFSingularities()
    sg.SetInputDataObject(s)
    sg.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "rot")
    sg.Update()
    o = pv.wrap(sg.GetOutputDataObject(0))
    assert int(o.field_data["singularity_index_total"][0]) == 2
    assert sorted(o["singularity_index"][o["singularity_index"] != 0]) == [1, 1]


def test_plugin_streamlines_from_seeds_and_spectral_flow() -> None:
    """Surface Streamlines from a Seeds input start at those points (snapped to the surface);
    the spectral flow of x along the rotation about z for t = π/2 is -y, like the trace one."""
    import pyvista as pv
    from vtkmodules.vtkCommonDataModel import vtkDataObject

    mod = _load_plugin()
    s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    s.cell_data["R"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    s.point_data["x"] = s.points[:, 0] / 0.5
    seeds = pv.PolyData(np.array([[0.5, 0.0, 0.0], [0.0, 0.0, 0.5], [0.3, 0.3, 0.2]]))
    st = mod.FVFStreamlines()
    st.SetInputDataObject(0, s)
    st.SetInputDataObject(1, seeds)
    st.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "R")
    st.Update()
    lines = pv.wrap(st.GetOutputDataObject(0))
    assert lines.n_lines == 6  # both directions from each of the 3 seeds
    d = np.linalg.norm(np.asarray(lines.points)[:, None] - seeds.points[None], axis=2).min(axis=0)
    assert d.max() < 0.05  # every seed is on a line
    fl = mod.FVFFlow()
    fl.SetMethod("spectral")
    fl.SetNumberOfFunctions(49)
    fl.SetInputDataObject(s)
    fl.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_POINTS, "x")
    fl.SetInputArrayToProcess(1, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "R")
    fl.SetTime(np.pi / 2)
    fl.Update()
    got = np.asarray(pv.wrap(fl.GetOutputDataObject(0))["fvf_flow"])
    assert np.abs(got + s.points[:, 1] / 0.5).max() < 0.05


def test_plugin_design_singularity_and_symmetry() -> None:
    """Design with a source at a point is the PyVista filter's design (validated against index
    truths in test_design and test_singularities), and its indices sum to χ = 2; with a
    symmetry under the mirror z = 0 the field satisfies V(S p) = dS V(p) (RMS error below 0.2
    of |V|), which the same design without the term does not (above 0.5)."""
    import pyvista as pv
    from scipy.spatial import cKDTree
    from vtkmodules.vtkCommonDataModel import vtkDataObject

    mod = _load_plugin()
    s = pv.Sphere(theta_resolution=32, phi_resolution=32)
    p = np.asarray(s.points)
    top = int(np.argmax(p[:, 0] + 0.3 * p[:, 2]))  # an interior point, not a pole
    de = mod.FVFDesign()
    de.SetNumberOfFunctions(64)
    de.SetNumberOfBasisFields(60)
    de.SetConstraintCells("")
    de.SetConstraintDirections("")
    de.SetSingularityPoints(str(top))
    de.SetSingularityKinds("source")
    de.SetKillingWeight(0.0)
    de.SetInputDataObject(s)
    de.Update()
    out = pv.wrap(de.GetOutputDataObject(0))
    sg = mod.FVFSingularities()
    sg.SetInputDataObject(out)
    sg.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_CELLS, "design")
    sg.Update()
    idx = pv.wrap(sg.GetOutputDataObject(0))
    assert int(idx.field_data["singularity_index_total"][0]) == 2
    import fvfviz  # noqa: F401  (the filters)

    ref = s.fvf_design(singularities=[(top, "source")], n_functions=64, n_basis_fields=60)
    W, V0 = np.asarray(ref["design"]), np.asarray(out["design"])
    assert np.sum(W * V0) / (np.linalg.norm(W) * np.linalg.norm(V0)) > 0.999

    c = np.asarray(s.cell_centers().points)
    mirror = cKDTree(c).query(c * [1.0, 1.0, -1.0])[1]
    cell = int(np.argmax(c[:, 2] + 0.5 * c[:, 0]))  # off the mirror plane

    def symmetry_error(symmetry: int) -> float:
        d = mod.FVFDesign()
        d.SetNumberOfFunctions(64)
        d.SetNumberOfBasisFields(60)
        d.SetConstraintCells(str(cell))
        d.SetConstraintDirections("0 1 0.2")
        d.SetKillingWeight(0.0)
        d.SetSymmetry(symmetry)
        d.SetSymmetryDirection(0.0, 0.0, 1.0)
        d.SetInputDataObject(s)
        d.Update()
        V = np.asarray(pv.wrap(d.GetOutputDataObject(0))["design"])
        return float(np.linalg.norm(V[mirror] - V * [1.0, 1.0, -1.0]) / np.linalg.norm(V))

    assert symmetry_error(1) < 0.2 < 0.5 < symmetry_error(0)


def test_plugin_joint_design_follows_the_correspondence() -> None:
    """Joint design on an ellipsoid and a rotated copy with renumbered points (an exact
    isometry), directions prescribed on the input only: coupled, the Target's field is the
    input's rotated (cos > 0.999 on the Target's own cells) and the library's joint_design; with
    coupling weight 0 it is zero (nothing constrains it)."""
    import pyvista as pv
    from vtkmodules.vtkCommonDataModel import vtkDataObject

    import fvfviz
    from fvfviz.core import shapes

    mod = _load_plugin()
    s = pv.Sphere(theta_resolution=30, phi_resolution=30).scale([1.0, 0.8, 0.6])
    p, f = np.asarray(s.points), s.regular_faces
    R = shapes.random_rotation(3)
    perm = np.random.default_rng(0).permutation(len(p))  # target point k = source point perm[k]
    inv = np.argsort(perm)
    tgt = pv.PolyData.from_regular_faces(p[perm] @ R.T, inv[f])
    s.point_data["corr"] = inv.astype(float)
    d = np.cross([0.0, 0.0, 1.0], s.cell_centers().points[5]) + np.array([0.0, 0.0, 0.3])

    def run(weight: float) -> tuple[np.ndarray, np.ndarray]:
        jd = mod.FVFJointDesign()
        jd.SetNumberOfFunctions(60)
        jd.SetNumberOfBasisFields(60)
        jd.SetConstraintCells("5")
        jd.SetConstraintDirections(" ".join(map(str, d)))
        jd.SetCouplingWeight(weight)
        jd.SetInputDataObject(0, s)
        jd.SetInputDataObject(1, tgt)
        jd.SetInputArrayToProcess(0, 0, 0, vtkDataObject.FIELD_ASSOCIATION_POINTS, "corr")
        jd.Update()
        a, b = (pv.wrap(jd.GetOutputDataObject(k)) for k in (0, 1))
        assert (b.n_points, b.n_cells) == (tgt.n_points, tgt.n_cells)
        return np.asarray(a["design"]), np.asarray(b["design"])

    A, B = run(1.0)
    exp = A @ R.T  # cell k of the target is cell k of the input, rotated
    assert np.sum(B * exp) / (np.linalg.norm(B) * np.linalg.norm(exp)) > 0.999
    assert np.dot(A[5], d) > 0  # the constraint's sense, not only its line
    lib = fvfviz.joint_design([s, tgt], [{"directions": [(5, d)], "killing": 1.0},
                                         {"killing": 1.0}], [(0, 1, inv, 1.0)],
                              n_functions=60, n_basis_fields=60)
    for mine, ref in ((A, lib[0]["design"]), (B, lib[1]["design"])):
        np.testing.assert_allclose(mine, ref, atol=1e-6 * np.abs(ref).max())
    A0, B0 = run(0.0)
    assert np.linalg.norm(B0) < 1e-9 * np.linalg.norm(A0)


# -- the plugin is the PyVista filters: same operation, same arrays, same refusals --------------

NF, ND = 40, 30  # small bases: the comparison is exact whatever the sizes


def _bumpy_icosphere(bumps: float = 0.12):
    """An icosphere with bumps (no symmetry; 0.5 makes the best AKVF's residual 0.09, above the
    warning's 0.05) and, as cell data, V: the tangent part of a constant
    direction (a field outside the span of any truncated basis), W: the tangent part of the
    rotation about z; f = x + yz as point data."""
    import pyvista as pv

    from fvfviz.core import shapes

    v, f = shapes.icosphere(3)
    v = v * (1.0 + bumps * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1]) + 0.05 * v[:, 2] ** 2)[:, None]
    return _with_fields(pv.PolyData.from_regular_faces(v, f))


def _with_fields(mesh):
    mesh = mesh.compute_normals(cell_normals=True, point_normals=False)
    n = np.asarray(mesh.cell_data.pop("Normals"))
    c = np.asarray(mesh.cell_centers().points)

    def tangent(X: np.ndarray) -> np.ndarray:
        return X - np.einsum("ij,ij->i", X, n)[:, None] * n

    mesh.cell_data["V"] = tangent(np.tile([0.3, 0.5, 0.8], (mesh.n_cells, 1)))
    mesh.cell_data["W"] = tangent(np.cross([0.0, 0.0, 1.0], c))
    p = np.asarray(mesh.points)
    mesh.point_data["f"] = p[:, 0] + p[:, 1] * p[:, 2]
    return mesh


def _renumbered_rotated_copy(mesh):
    """The mesh rotated, its points renumbered, and the correspondence (a point array corr of the
    mesh: the copy's id of each point)."""
    import pyvista as pv

    from fvfviz.core import shapes

    p, f = np.asarray(mesh.points), mesh.regular_faces
    perm = np.random.default_rng(1).permutation(len(p))
    inv = np.argsort(perm)
    target = pv.PolyData.from_regular_faces(p[perm] @ shapes.random_rotation(5).T, inv[f])
    src = mesh.copy()
    src.point_data["corr"] = inv.astype(float)  # VTK ids as floats, as ParaView's often are
    return src, target, inv


@pytest.fixture(scope="module")
def plugin():
    return _load_plugin()


@pytest.fixture(scope="module", params=["bumpy icosphere", "seamed vase"])
def surface(request):
    return _bumpy_icosphere() if request.param == "bumpy icosphere" else _with_fields(
        _seamed_vase())


_CELLS, _POINTS = 1, 0  # vtkDataObject.FIELD_ASSOCIATION_CELLS / _POINTS


def _run(plugin, cls: str, meshes, arrays=(), **properties):
    """The plugin's filter ``cls`` on ``meshes`` with the input arrays ``arrays`` ((association,
    name) per index) and properties (``Name=value`` calls SetName(value); a tuple is spread);
    returns the algorithm, not updated."""
    alg = getattr(plugin, cls)()
    for k, m in enumerate(meshes):
        alg.SetInputDataObject(k, m)
    for k, (assoc, name) in enumerate(arrays):
        alg.SetInputArrayToProcess(k, 0, 0, assoc, name)
    for name, value in properties.items():
        getattr(alg, f"Set{name}")(*value if isinstance(value, tuple) else (value,))
    return alg


def _outputs(alg) -> list:
    import pyvista as pv

    assert alg.Update() is not False
    return [pv.wrap(alg.GetOutputDataObject(k)) for k in range(alg.GetNumberOfOutputPorts())]


def _assert_same_arrays(mine, ref, given) -> int:
    """Every array the filter added to ``given`` (point, cell, field data) is in the plugin's
    output, equal to 1e-10 relative (exactly for integers and strings); the number compared."""
    n = 0
    for where in ("point_data", "cell_data", "field_data"):
        ours, theirs, old = getattr(mine, where), getattr(ref, where), getattr(given, where)
        for name in set(theirs.keys()) - set(old.keys()):
            assert name in ours.keys(), (where, name, sorted(ours.keys()))
            a, b = np.asarray(ours[name]), np.asarray(theirs[name])
            assert a.shape == b.shape, (name, a.shape, b.shape)
            if b.dtype.kind in "fc":
                assert np.array_equal(np.isnan(a), np.isnan(b)), name
                a, b = np.nan_to_num(a), np.nan_to_num(b)
                assert np.linalg.norm(a - b) <= 1e-10 * np.linalg.norm(b), (
                    name, np.linalg.norm(a - b) / np.linalg.norm(b))
            else:
                assert np.array_equal(a, b), name
            n += 1
    assert mine.cell_data.active_vectors_name == ref.cell_data.active_vectors_name
    assert mine.point_data.active_scalars_name == ref.point_data.active_scalars_name
    return n


def _cases(mesh):
    """(plugin filter, input arrays, its properties, the same with the filter) for each operation."""
    import fvfviz

    top, other = (int(i) for i in mesh.regular_faces[3, :2])  # two points used by faces
    basis = "hodge" if mesh.n_points < 1000 else "gradient"  # the Hodge basis: small mesh only
    sizes: dict[str, Any] = {"NumberOfFunctions": NF, "NumberOfBasisFields": ND}
    kw: dict[str, Any] = {"n_functions": NF, "n_basis_fields": ND}
    vw = ((_CELLS, "V"), (_CELLS, "W"))
    fv = ((_POINTS, "f"), (_CELLS, "V"))
    return {
        "akvf": ("FVFAKVF", (), dict(NumberOfFields=3, **sizes),
                 lambda m: fvfviz.akvf(m, 3, **kw)),
        "akvf killing_energy": ("FVFAKVF", (), {"NumberOfFields": 2, "Method": "killing_energy"},
                                lambda m: fvfviz.akvf(m, 2, method="killing_energy")),
        "flow spectral": ("FVFFlow", fv, {"Time": 0.7, "Method": "spectral",
                                          "NumberOfFunctions": NF},
                          lambda m: fvfviz.flow(m, "f", 0.7, field="V", method="spectral",
                                                n_functions=NF)),
        "flow auto": ("FVFFlow", ((_POINTS, "f"), (_CELLS, "W")), {"Time": -0.4,
                                                                   "NumberOfFunctions": NF},
                      lambda m: fvfviz.flow(m, "f", -0.4, field="W", n_functions=NF)),
        "lie_bracket": ("FVFLieBracket", vw, sizes,
                        lambda m: fvfviz.lie_bracket(m, "V", "W", **kw)),
        "covariant_derivative": ("FVFCovariantDerivative", vw, sizes,
                                 lambda m: fvfviz.covariant_derivative(m, "V", "W", **kw)),
        "symmetrize": ("FVFSymmetrize", fv, {"Tolerance": 0.05, "NumberOfFunctions": NF},
                       lambda m: fvfviz.symmetrize(m, "f", field="V", tol=0.05, n_functions=NF)),
        "design": ("FVFDesign", (), dict(
            ConstraintCells="5 40", ConstraintDirections="0 0 1 1 0 0", ZeroPoints=str(other),
            SingularityPoints=str(top), SingularityKinds="clockwise_vortex", KillingWeight=0.5,
            Symmetry=1, SymmetryDirection=(0.0, 0.0, 1.0), SymmetryWeight=0.3, Basis=basis,
            OutputArrayName="D", **sizes),
            lambda m: fvfviz.design(m, directions=[(5, (0, 0, 1)), (40, (1, 0, 0))],
                                    zeros=[other], singularities=[(top, "clockwise vortex")],
                                    killing=0.5, symmetries=[({"reflection": (0, 0, 1)}, 0.3)],
                                    basis=basis, name="D", **kw)),
        "self_map": ("FVFSelfMap", (), {"Kind": 1, "Direction": (0.0, 0.0, 1.0), "Angle": 90.0,
                                        "NumberOfFunctions": NF},
                     lambda m: fvfviz.self_map(m, rotation_axis=(0, 0, 1), angle=np.pi / 2,
                                               n_functions=NF)),
        "gradient": ("FVFGradient", ((_POINTS, "f"),), {"Rotated": 1},
                     lambda m: fvfviz.gradient(m, "f", rotated=True)),
        "singularities": ("FVFSingularities", ((_CELLS, "V"),), {},
                          lambda m: fvfviz.singularities(m, "V")),
        "hodge": ("FVFHodge", ((_CELLS, "V"),), {}, lambda m: fvfviz.hodge(m, "V")),
        "topology": ("FVFTopology", ((_CELLS, "V"),), {"EndRadius": 1.5},
                     lambda m: fvfviz.topology(m, "V", end_radius=1.5)),
    }


@pytest.mark.parametrize("case", ["akvf", "akvf killing_energy", "flow spectral", "flow auto",
                                  "lie_bracket", "covariant_derivative", "symmetrize", "design",
                                  "self_map", "gradient", "singularities", "hodge",
                                  "topology"])
def test_plugin_gives_the_filters_arrays(plugin, surface, case) -> None:
    """Each FVF filter's arrays are the PyVista filter's to 1e-10 relative, on a bumpy icosphere
    whose field V lies outside the basis' span (the plugin's spectral flow and symmetrize used to
    project V on the N_D basis first: 5e-3 apart) and on a seamed vase (duplicate points)."""
    cls, arrays, properties, reference = _cases(surface)[case]
    (mine,) = _outputs(_run(plugin, cls, [surface], arrays, **properties))
    assert _assert_same_arrays(mine, reference(surface), surface) >= 1


@pytest.mark.parametrize("method", ["pushforward", "differential"])
def test_plugin_transport_and_joint_design_give_the_filters_arrays(plugin, method) -> None:
    """Transport (on the Target's own cells) and Joint Design (both ports) give the filters'
    arrays to 1e-10 relative, the correspondence a float point array of ids."""
    import fvfviz

    src, target, inv = _renumbered_rotated_copy(_bumpy_icosphere())
    sizes = {"NumberOfFunctions": NF, "NumberOfBasisFields": ND}
    (mine,) = _outputs(_run(plugin, "FVFTransport", [src, target],
                            ((_CELLS, "V"), (_POINTS, "corr")), Method=method, **sizes))
    ref = fvfviz.transport(src, target, "V", correspondence=inv, method=method,
                           n_functions=NF, n_basis_fields=ND)
    assert _assert_same_arrays(mine, ref, target) >= (1 if method == "differential" else 5)
    if method == "pushforward":
        return
    jd = _run(plugin, "FVFJointDesign", [src, target], ((_POINTS, "corr"),),
              ConstraintCells="5", ConstraintDirections="0 0.2 1", KillingWeight=0.5,
              CouplingWeight=2.0, **sizes)
    refs = fvfviz.joint_design([src, target], [{"directions": [(5, (0, 0.2, 1))], "killing": 0.5},
                                               {"killing": 0.5}], [(0, 1, inv, 2.0)],
                               n_functions=NF, n_basis_fields=ND)
    for mine_k, ref_k, given in zip(_outputs(jd), refs, (src, target), strict=True):
        assert _assert_same_arrays(mine_k, ref_k, given) >= 1


def _refusal(alg) -> str:
    """The exception a failing update raised in RequestData (VTK reports it and the update
    returns False), as ``"ValueError: message"``."""
    caught: list[Exception] = []
    inner = alg.RequestData

    def spy(*args):
        try:
            return inner(*args)
        except Exception as exc:
            caught.append(exc)
            raise

    alg.RequestData = spy
    assert alg.Update() is False
    assert len(caught) == 1
    return f"{type(caught[0]).__name__}: {caught[0]}"


def test_plugin_refuses_what_the_filters_refuse(plugin) -> None:
    """The same bad options give the same exception and message as the filters: more fields than
    basis fields (the plugin used to clamp), too few functions for the basis
    (min_functions_for, skipped before), unknown methods, a tolerance out of range, a bool for
    an int, an unselected field without active vectors."""
    import fvfviz

    mesh = _bumpy_icosphere()
    fv = ((_POINTS, "f"), (_CELLS, "V"))
    cases: list[tuple[tuple[str, tuple, dict[str, Any]], Any]] = [
        (("FVFAKVF", (), {"NumberOfFields": 31, "NumberOfFunctions": NF,
                          "NumberOfBasisFields": ND}),
         lambda: fvfviz.akvf(mesh, 31, n_functions=NF, n_basis_fields=ND)),
        (("FVFAKVF", (), {"NumberOfFunctions": 6, "NumberOfBasisFields": ND}),
         lambda: fvfviz.akvf(mesh, n_functions=6, n_basis_fields=ND)),
        (("FVFAKVF", (), {"Method": "spectral"}), lambda: fvfviz.akvf(mesh, method="spectral")),
        (("FVFAKVF", (), {"NumberOfFields": True}), lambda: fvfviz.akvf(mesh, True)),
        (("FVFFlow", fv, {"Method": "rk4", "Time": 1.0}),
         lambda: fvfviz.flow(mesh, "f", 1.0, field="V", method="rk4")),
        (("FVFSymmetrize", fv, {"Tolerance": 2.0}),
         lambda: fvfviz.symmetrize(mesh, "f", field="V", tol=2.0)),
        (("FVFTransport", (), {"Method": "nearest"}),
         lambda: fvfviz.transport(mesh, mesh, "V", correspondence=np.arange(mesh.n_points),
                                  method="nearest")),
        (("FVFDesign", (), {"ConstraintCells": str(mesh.n_cells), "NumberOfFunctions": NF,
                            "NumberOfBasisFields": ND}),
         lambda: fvfviz.design(mesh, directions=[(mesh.n_cells, (1, 0, 0))], n_functions=NF,
                               n_basis_fields=ND)),
    ]
    for (cls, arrays, properties), reference in cases:
        with pytest.raises((ValueError, TypeError)) as exc:
            reference()
        meshes = [mesh, mesh] if cls == "FVFTransport" else [mesh]
        alg = _run(plugin, cls, meshes, arrays, **properties)
        assert _refusal(alg) == f"{exc.type.__name__}: {exc.value}", cls
    bare = mesh.copy()
    bare.GetCellData().SetActiveVectors(None)
    bare.cell_data.remove("V")
    bare.cell_data.remove("W")
    message = _refusal(_run(plugin, "FVFSingularities", [bare]))
    assert message == "ValueError: Vector Field: select an input array (the input has no active " \
                      "cell vectors).", message


def test_plugin_warns_like_the_filters(plugin) -> None:
    """A field off the surface is projected with the filters' NonTangentFieldWarning (the plugin
    used to project silently) and gives their arrays; a shape without a symmetry gets the
    AKVFQualityWarning."""
    import fvfviz
    from fvfviz.core import NonTangentFieldWarning
    from fvfviz.ops import AKVFQualityWarning

    mesh = _bumpy_icosphere()
    mesh.cell_data["U"] = np.tile([0.3, 0.5, 0.8], (mesh.n_cells, 1))  # not tangent
    alg = _run(plugin, "FVFSingularities", [mesh], ((_CELLS, "U"),))
    with pytest.warns(NonTangentFieldWarning):
        (mine,) = _outputs(alg)
    with pytest.warns(NonTangentFieldWarning):
        ref = fvfviz.singularities(mesh, "U")
    _assert_same_arrays(mine, ref, mesh)
    with pytest.warns(AKVFQualityWarning):
        _outputs(_run(plugin, "FVFAKVF", [_bumpy_icosphere(0.5)], NumberOfFunctions=NF,
                      NumberOfBasisFields=ND))


def _child(e: ET.Element, tag: str) -> ET.Element:
    found = e.find(tag)
    assert found is not None, (e.get("name"), tag)
    return found


def _get(e: ET.Element, key: str) -> str:
    value = e.get(key)
    assert value is not None, (e.get("name"), key)
    return value


def test_plugin_properties_are_the_specs(plugin) -> None:
    """Each operation has its filter; every option of a number, bool or choice kind has a
    property generated from the spec (the setter its XML names; the spec's label, default,
    choices, bounds and help) unless the filter sets it from hand-written properties; the input
    arrays are the spec's inputs in order; the legacy property names stay, in a fixed order."""
    from fvfviz import ops

    classes: list[Any] = [c for c in vars(plugin).values()
                          if isinstance(c, type) and issubclass(c, plugin._OpFilter)]
    filters = {c.OP: c for c in classes if c.OP}
    assert set(filters) == set(ops.OPERATIONS)
    for name, op in ops.OPERATIONS.items():
        cls = filters[name]
        xml = {k: ET.fromstring(x) for k, x in cls.GENERATED.items()}
        shown = [opt for opt in op.spec.options
                 if opt.kind in plugin._SCALAR_KINDS and opt.name not in cls.HAND_WRITTEN]
        assert len(xml) == len(shown) + len(op.spec.inputs), (name, sorted(xml))
        for opt in shown:
            prop, label = plugin._property_name(opt)
            e = xml[f"Set{prop}"]
            assert (e.get("name"), e.get("label"), e.get("command")) == (prop, label, f"Set{prop}")
            assert callable(getattr(cls, f"Set{prop}"))
            assert " ".join(opt.help.split()) in str(_child(e, "Documentation").text)
            default = cls.PROPERTY_DEFAULTS.get(opt.name, opt.default)
            if opt.choices:
                entries = [x.get("text") for x in _child(e, "EnumerationDomain")]
                assert entries == list(opt.choices)
                assert entries[int(_get(e, "default_values"))] == default
            elif opt.kind == "bool":
                assert e.tag == "IntVectorProperty" and e.find("BooleanDomain") is not None
                assert int(_get(e, "default_values")) == int(default)
            elif opt.kind in ("int", "float", "floats"):
                assert e.tag == ("IntVectorProperty" if opt.kind == "int" else
                                 "DoubleVectorProperty")
                domain = "IntRangeDomain" if opt.kind == "int" else "DoubleRangeDomain"
                for bound in ("minimum", "maximum"):
                    if getattr(opt, bound) is not None:
                        assert float(_get(_child(e, domain), bound[:3])) == getattr(opt, bound)
                assert float(_get(e, "default_values")) == (default or 0)
            else:
                assert e.tag == "StringVectorProperty"
                assert e.get("default_values") == (default or "")
        selections = [e for e in xml.values() if e.get("command") == "SetInputArrayToProcess"]
        assert [int(_get(e, "default_values")) for e in selections] == list(
            range(len(op.spec.inputs)))
        for e, inp in zip(selections, op.spec.inputs, strict=True):
            assert _child(e, "ArrayListDomain").get("attribute_type") == (
                "Vectors" if inp.kind == "cell_vectors" else "Scalars")
    assert list(filters["akvf"].GENERATED) == [
        "SetNumberOfFields", "SetMethod", "SetNumberOfFunctions", "SetNumberOfBasisFields",
        "SetBasis"]
    assert list(filters["symmetrize"].GENERATED)[2:] == [
        "SetTolerance", "SetNumberOfFunctions", "SetOutputArrayName"]


def test_plugin_says_which_factorization_ran_and_warns_once_for_superlu(monkeypatch,
                                                                         tmp_path) -> None:
    """#31.6: with cholespy hidden (ParaView's Python without the wheel) the AKVF's output says
    superlu in its field data and the plugin warns once per session, naming the fix documented
    in docs/paraview.rst (pip install --target, PYTHONPATH); a second filter in the same session
    does not warn again. With cholespy: cholmod, and no warning. A later session whose
    $FVFVIZ_CACHE_DIR holds the bases says cache (no eigen-solve ran), and does not warn."""
    import warnings

    pytest.importorskip("cholespy")
    from fvfviz.core.cache import SpaceCache
    from fvfviz.ops import _common

    mesh = _bumpy_icosphere()
    directory = tmp_path / "bases"
    monkeypatch.setenv("FVFVIZ_CACHE_DIR", str(directory))
    docs = (ROOT / "docs" / "paraview.rst").read_text(encoding="utf-8")
    with monkeypatch.context() as mp:
        mp.setitem(__import__("sys").modules, "cholespy", None)
        slow = _load_plugin()  # a fresh module: its own session flag and cache
        assert slow.FACTORIZATION_FIELD == _common.FACTORIZATION_FIELD
        with pytest.warns(slow.SlowFactorizationWarning) as rec:
            (out,) = _outputs(_run(slow, "FVFAKVF", [mesh], NumberOfFunctions=NF,
                                   NumberOfBasisFields=ND))
        assert len([w for w in rec if issubclass(w.category, slow.SlowFactorizationWarning)]) == 1
        text = str(rec[0].message)
        assert "SuperLU" in text and "pip install --target" in text and "PYTHONPATH" in text
        assert "pip install --target ~/.local/lib/fvfviz-paraview cholespy" in docs
        assert list(out.field_data["fvf_factorization_backend"]) == ["superlu"]
        with warnings.catch_warnings():
            warnings.simplefilter("error", slow.SlowFactorizationWarning)
            (again,) = _outputs(_run(slow, "FVFAKVF", [_bumpy_icosphere(0.2)],
                                     NumberOfFunctions=NF, NumberOfBasisFields=ND))
        assert list(again.field_data["fvf_factorization_backend"]) == ["superlu"]
    for session, expected in (("no directory", "cholmod"), ("directory", "cache")):
        fast = _load_plugin()
        if session == "no directory":
            fast._CACHE = SpaceCache(maxsize=4)
        with warnings.catch_warnings():
            warnings.simplefilter("error", fast.SlowFactorizationWarning)
            (out,) = _outputs(_run(fast, "FVFAKVF", [mesh], NumberOfFunctions=NF,
                                   NumberOfBasisFields=ND))
        assert list(out.field_data["fvf_factorization_backend"]) == [expected], session
