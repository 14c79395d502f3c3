"""ParaView / VTK pipeline plugin: functional vector fields (fvfviz.core only).

Load it in ParaView with Tools → Manage Plugins → Load New (this file), or ``LoadPlugin(path,
ns=globals())`` in pvpython/pvbatch. The filters appear under Filters → FVF:

- **FVF AKVF**: approximately Killing vector fields (cell arrays ``akvf_0`` ...).
- **FVF Flow**: flow a point array along a cell vector field for a time t (``fvf_flow``, by
  characteristics).
- **FVF Lie Bracket**: the bracket of two cell vector fields (``lie_bracket``).
- **FVF Covariant Derivative**: ∇_A B of two cell vector fields (``covariant_derivative``).
- **FVF Symmetrize**: a point array projected on the kernel of a field's operator
  (``symmetrized``: the part invariant under the field's flow).
- **FVF Design**: a field from direction constraints at cells plus a Killing term (``design``).
- **FVF Surface Streamlines**: exact flow lines of a cell vector field on the surface.

Each filter works on the triangulated surface of its input with coincident points merged (the
output is that surface, carrying the input's arrays). The same classes work in plain VTK
pipelines: ``alg = FVFAKVF(); alg.SetInputDataObject(polydata); alg.Update()``.

Only ``fvfviz.core`` (numpy + scipy) is used, so ParaView's own Python runs it. The fvfviz
source tree next to this file is put on ``sys.path`` if ``fvfviz`` is not importable.

Debian's ParaView 5.11 on Python 3.11 needs ``inspect.getargspec``: put this folder on
``PYTHONPATH`` so that its ``sitecustomize.py`` restores it (see the docs).
"""

from __future__ import annotations

import inspect
import os
import sys
from pathlib import Path

if not hasattr(inspect, "getargspec"):  # ParaView 5.11's decorators call it (gone in 3.11)
    inspect.getargspec = inspect.getfullargspec  # type: ignore[attr-defined]


def _import_fvfviz() -> None:
    """Make ``fvfviz`` importable in ParaView's own Python without putting any other package on
    ``sys.path`` (a venv's numpy would clash with ParaView's): the package is loaded from this
    file's location, inside an installed fvfviz (``fvfviz/paraview_plugin/``) or beside a
    source checkout's ``fvfviz/`` (``filters/``)."""
    import importlib.util

    here = Path(__file__).resolve().parent
    for pkg in (here.parent, here.parent / "fvfviz"):
        if pkg.name == "fvfviz" and (pkg / "core" / "__init__.py").is_file():
            spec = importlib.util.spec_from_file_location(
                "fvfviz", pkg / "__init__.py", submodule_search_locations=[str(pkg)])
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            sys.modules["fvfviz"] = module
            spec.loader.exec_module(module)
            return
    raise ImportError(f"fvfviz not found: install it, or keep this plugin in its place ({here}).")


try:
    import fvfviz.core  # noqa: F401
except ImportError:
    _import_fvfviz()

import numpy as np
from vtkmodules.numpy_interface import dataset_adapter as dsa
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.util.vtkAlgorithm import VTKPythonAlgorithmBase
from vtkmodules.vtkCommonDataModel import vtkDataObject, vtkPolyData
from vtkmodules.vtkFiltersCore import vtkCleanPolyData, vtkTriangleFilter

from fvfviz import core as fc
from fvfviz.core import dec, trace
from fvfviz.core.cache import SpaceCache
from fvfviz.core.mesh import TriMesh, validate_mesh

try:  # inside ParaView: proxy decorators; in plain VTK they are no-ops
    from paraview.util.vtkAlgorithm import smdomain, smhint, smproperty, smproxy
except ImportError:  # pragma: no cover - plain VTK
    class _NoOp:
        def __getattr__(self, name):
            def deco(*args, **kwargs):
                return lambda f: f
            return deco

    smdomain = smhint = smproperty = smproxy = _NoOp()

# bases are reused while the mesh is unchanged; with $FVFVIZ_CACHE_DIR, across sessions too
_CACHE = SpaceCache(maxsize=4, directory=os.environ.get("FVFVIZ_CACHE_DIR") or None)


def _surface(pd: vtkPolyData) -> tuple[vtkPolyData, TriMesh]:
    """Triangulate and merge coincident points; returns the surface and its validated mesh."""
    tri = vtkTriangleFilter()
    tri.SetInputData(pd)
    tri.PassLinesOff()
    tri.PassVertsOff()
    clean = vtkCleanPolyData()
    clean.SetInputConnection(tri.GetOutputPort())
    clean.PointMergingOn()
    clean.SetTolerance(0.0)
    clean.Update()
    surf = vtkPolyData()
    surf.ShallowCopy(clean.GetOutput())
    w = dsa.WrapDataObject(surf)
    # after the triangle filter every cell is a triangle (VTK >= 9.0 connectivity array)
    polys = vtk_to_numpy(surf.GetPolys().GetConnectivityArray()).reshape(-1, 3)
    return surf, validate_mesh(np.asarray(w.Points, dtype=np.float64), polys.astype(np.int64))


def _vectors(surf: vtkPolyData, name: str, mesh: TriMesh) -> np.ndarray:
    arr = dsa.WrapDataObject(surf).CellData[name]
    if arr is None or isinstance(arr, dsa.VTKNoneArray):
        raise ValueError(f"no cell array named {name!r}: vector fields are cell data.")
    v = np.asarray(arr, dtype=np.float64)
    if v.shape != (mesh.n_faces, 3):
        raise ValueError(f"cell array {name!r} must have 3 components, got shape {v.shape}.")
    return dec.tangent_part(mesh, v)[0]


def _array_name(alg: VTKPythonAlgorithmBase, idx: int) -> str:
    info = alg.GetInputArrayInformation(idx)
    if info is None or not info.Has(vtkDataObject.FIELD_NAME()):
        raise ValueError("select an input array.")
    return info.Get(vtkDataObject.FIELD_NAME())


def _add(surf: vtkPolyData, name: str, values: np.ndarray, *, cells: bool) -> None:
    w = dsa.WrapDataObject(surf)
    (w.CellData if cells else w.PointData).append(np.ascontiguousarray(values), name)
    if cells and values.ndim == 2:
        surf.GetCellData().SetActiveVectors(name)


_VECTORS_XML = """
<StringVectorProperty name="{name}" label="{label}" command="SetInputArrayToProcess"
    number_of_elements="5" element_types="0 0 0 0 2" default_values="{idx}">
  <ArrayListDomain name="array_list" attribute_type="Vectors" input_domain_name="input_array">
    <RequiredProperties><Property name="Input" function="Input"/></RequiredProperties>
  </ArrayListDomain>
  <Documentation>{doc}</Documentation>
</StringVectorProperty>"""

_SCALARS_XML = """
<StringVectorProperty name="{name}" label="{label}" command="SetInputArrayToProcess"
    number_of_elements="5" element_types="0 0 0 0 2" default_values="{idx}">
  <ArrayListDomain name="array_list" attribute_type="Scalars" input_domain_name="input_array">
    <RequiredProperties><Property name="Input" function="Input"/></RequiredProperties>
  </ArrayListDomain>
  <Documentation>{doc}</Documentation>
</StringVectorProperty>"""


class _FVFBase(VTKPythonAlgorithmBase):
    def __init__(self) -> None:
        super().__init__(nInputPorts=1, nOutputPorts=1, outputType="vtkPolyData")
        self._nf, self._nd = 100, 100

    def _space(self, mesh: TriMesh) -> fc.FVFSpace:
        nf = min(self._nf, mesh.n_vertices)
        return _CACHE.get(mesh, n_functions=nf, n_basis_fields=self._nd, basis="gradient")

    def FillInputPortInformation(self, port, info):
        info.Set(self.INPUT_REQUIRED_DATA_TYPE(), "vtkPolyData")
        return 1

    def _two_fields(self, inInfo, outInfo, name: str, compute) -> int:
        """Output cell array ``name`` = the field of ``compute(space, a, b)`` (coefficients), for
        the cell vector arrays selected as input arrays 0 and 1 (coefficients ``a``, ``b``)."""
        surf, mesh = _surface(vtkPolyData.GetData(inInfo[0]))
        space = self._space(mesh)
        a, b = (space.coefficients(_vectors(surf, _array_name(self, k), mesh)) for k in (0, 1))
        _add(surf, name, space.field(compute(space, a, b)), cells=True)
        vtkPolyData.GetData(outInfo).ShallowCopy(surf)
        return 1


def _with_int_property(cls, name: str, label: str, attr: str, default: int, lo: int, hi: int):
    """Add an integer property setting ``self.<attr>``. ParaView reads properties from the
    class's own ``__dict__`` only, and takes the command from the setter's name, so the setter is
    named ``Set<name>`` before it is decorated and injected (not inherited)."""

    def setter(self, n):
        setattr(self, attr, int(n))
        self.Modified()

    setter.__name__ = setter.__qualname__ = f"Set{name}"
    setter = smdomain.intrange(min=lo, max=hi)(setter)
    setter = smproperty.intvector(name=name, label=label, default_values=default)(setter)
    setattr(cls, f"Set{name}", setter)
    return cls


def _fvf_filter(name: str, label: str, *, n_functions: bool = True,
                n_basis_fields: bool = True):
    """The decorators every FVF filter shares: proxy, menu, one vtkPolyData input, N_f / N_D."""

    def deco(cls):
        if n_basis_fields:
            cls = _with_int_property(cls, "NumberOfBasisFields", "Number Of Basis Fields", "_nd",
                                     100, 2, 500)
        if n_functions:
            cls = _with_int_property(cls, "NumberOfFunctions", "Number Of Functions", "_nf",
                                     100, 4, 500)
        cls = smdomain.datatype(dataTypes=["vtkPolyData"], composite_data_supported=False)(cls)
        cls = smproperty.input(name="Input", port_index=0)(cls)
        cls = smhint.xml('<ShowInMenu category="FVF"/>')(cls)
        return smproxy.filter(name=name, label=label)(cls)

    return deco


@_fvf_filter("FVFAKVF", "FVF AKVF")
class FVFAKVF(_FVFBase):
    """Approximately Killing vector fields (cell arrays akvf_0 ...), residuals in field data."""

    def __init__(self) -> None:
        super().__init__()
        self._n = 1

    @smproperty.intvector(name="NumberOfFields", label="Number Of Fields", default_values=1)
    @smdomain.intrange(min=1, max=20)
    def SetNumberOfFields(self, n):
        self._n = int(n)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        surf, mesh = _surface(vtkPolyData.GetData(inInfo[0]))
        space = self._space(mesh)
        coeffs, res = fc.akvf(space, min(self._n, space.n_basis_fields))
        for k, c in enumerate(coeffs):
            _add(surf, f"akvf_{k}", space.field(c), cells=True)
        surf.GetCellData().SetActiveVectors("akvf_0")
        dsa.WrapDataObject(surf).FieldData.append(np.asarray(res), "akvf_residuals")
        vtkPolyData.GetData(outInfo).ShallowCopy(surf)
        return 1


@_fvf_filter("FVFFlow", "FVF Flow", n_functions=False, n_basis_fields=False)
class FVFFlow(_FVFBase):
    """Flow of a point scalar along a cell vector field, f ∘ Φ^t: every point follows its exact
    flow line and takes the interpolated value there (stable: values stay in range)."""

    def __init__(self) -> None:
        super().__init__()
        self._t = 1.0

    @smproperty.xml(_SCALARS_XML.format(name="SelectFunction", label="Function", idx=0,
                                        doc="Point scalar array to flow."))
    def SetFunctionArray(self, *args):
        pass

    @smproperty.xml(_VECTORS_XML.format(name="SelectField", label="Vector Field", idx=1,
                                        doc="Cell vector field to flow along."))
    def SetFieldArray(self, *args):
        pass

    @smproperty.doublevector(name="Time", label="Time", default_values=1.0)
    def SetTime(self, t):
        self._t = float(t)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        surf, mesh = _surface(vtkPolyData.GetData(inInfo[0]))
        fname, vname = _array_name(self, 0), _array_name(self, 1)
        arr = dsa.WrapDataObject(surf).PointData[fname]
        if arr is None or isinstance(arr, dsa.VTKNoneArray):
            raise ValueError(f"Function: no point array named {fname!r} (the function to flow is "
                             "point data).")
        f = np.asarray(arr, dtype=np.float64)
        if f.shape != (mesh.n_vertices,):
            raise ValueError(f"Function: {fname!r} must be a point array with one component, "
                             f"got shape {f.shape}; pick a scalar array (or one component).")
        V = _vectors(surf, vname, mesh)
        vals, _ = fc.flow_trace(mesh, V, f, self._t)
        _add(surf, "fvf_flow", vals, cells=False)
        surf.GetPointData().SetActiveScalars("fvf_flow")
        vtkPolyData.GetData(outInfo).ShallowCopy(surf)
        return 1


@_fvf_filter("FVFLieBracket", "FVF Lie Bracket")
class FVFLieBracket(_FVFBase):
    """The Lie bracket [A, B] of two cell vector fields, from D_A D_B - D_B D_A."""

    @smproperty.xml(_VECTORS_XML.format(name="SelectFieldA", label="Field A", idx=0,
                                        doc="First cell vector field."))
    def SetFieldA(self, *args):
        pass

    @smproperty.xml(_VECTORS_XML.format(name="SelectFieldB", label="Field B", idx=1,
                                        doc="Second cell vector field."))
    def SetFieldB(self, *args):
        pass

    def RequestData(self, request, inInfo, outInfo):
        return self._two_fields(inInfo, outInfo, "lie_bracket",
                                lambda space, a, b: fc.lie_bracket(space, a, b)[0])


@_fvf_filter("FVFCovariantDerivative", "FVF Covariant Derivative")
class FVFCovariantDerivative(_FVFBase):
    """The covariant derivative ∇_A B of two cell vector fields (Koszul formula, Eq. 7)."""

    @smproperty.xml(_VECTORS_XML.format(name="SelectFieldA", label="Field A", idx=0,
                                        doc="The direction A of differentiation (cell vectors)."))
    def SetFieldA(self, *args):
        pass

    @smproperty.xml(_VECTORS_XML.format(name="SelectFieldB", label="Field B", idx=1,
                                        doc="The field B that is differentiated (cell vectors)."))
    def SetFieldB(self, *args):
        pass

    def RequestData(self, request, inInfo, outInfo):
        return self._two_fields(inInfo, outInfo, "covariant_derivative", fc.covariant_derivative)


@_fvf_filter("FVFSymmetrize", "FVF Symmetrize", n_basis_fields=True)
class FVFSymmetrize(_FVFBase):
    """A point function projected on the numerical kernel of a field's operator D_V: the part
    of it that the field's flow leaves unchanged (Section 5.2, Fig. 10)."""

    def __init__(self) -> None:
        super().__init__()
        self._tol = 0.02

    @smproperty.xml(_SCALARS_XML.format(name="SelectFunction", label="Function", idx=0,
                                        doc="Point scalar array to symmetrize."))
    def SetFunctionArray(self, *args):
        pass

    @smproperty.xml(_VECTORS_XML.format(name="SelectField", label="Vector Field", idx=1,
                                        doc="Cell vector field (e.g. an AKVF) whose flow "
                                            "defines the symmetry."))
    def SetFieldArray(self, *args):
        pass

    @smproperty.xml("""
<DoubleVectorProperty name="Tolerance" label="Kernel Tolerance" command="SetTolerance"
    number_of_elements="1" default_values="0.02">
  <DoubleRangeDomain name="range" min="0" max="1"/>
  <Documentation>Singular values of D_V below this fraction of the largest span the kernel.
  </Documentation>
</DoubleVectorProperty>""")
    def SetTolerance(self, tol):
        if not 0 <= float(tol) <= 1:
            raise ValueError(f"Tolerance must be in [0, 1], got {tol}.")
        self._tol = float(tol)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        surf, mesh = _surface(vtkPolyData.GetData(inInfo[0]))
        fname = _array_name(self, 0)
        arr = dsa.WrapDataObject(surf).PointData[fname]
        if arr is None or isinstance(arr, dsa.VTKNoneArray) or np.shape(arr) != (mesh.n_vertices,):
            raise ValueError(f"Function: {fname!r} must be a point array with one component.")
        space = self._space(mesh)
        D = space.operator(space.coefficients(_vectors(surf, _array_name(self, 1), mesh)))
        f_sym, _ = fc.symmetrize(space.lb, D, np.asarray(arr, dtype=np.float64), tol=self._tol)
        _add(surf, "symmetrized", f_sym, cells=False)
        surf.GetPointData().SetActiveScalars("symmetrized")
        vtkPolyData.GetData(outInfo).ShallowCopy(surf)
        return 1


@_fvf_filter("FVFDesign", "FVF Design")
class FVFDesign(_FVFBase):
    """A field from direction constraints (cell ids and vectors) plus a Killing term."""

    def __init__(self) -> None:
        super().__init__()
        self._cells: list[int] = [0]
        self._dirs: list[float] = [1.0, 0.0, 0.0]
        self._killing = 1.0

    @smproperty.stringvector(name="ConstraintCells", label="Constraint Cells",
                             default_values="0")
    def SetConstraintCells(self, text):
        self._cells = [int(c) for c in str(text).split()]
        self.Modified()

    @smproperty.stringvector(name="ConstraintDirections", label="Constraint Directions",
                             default_values="1 0 0")
    def SetConstraintDirections(self, text):
        self._dirs = [float(x) for x in str(text).split()]
        self.Modified()

    @smproperty.doublevector(name="KillingWeight", label="Killing Weight", default_values=1.0)
    def SetKillingWeight(self, w):
        self._killing = float(w)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        surf, mesh = _surface(vtkPolyData.GetData(inInfo[0]))
        if len(self._dirs) != 3 * len(self._cells):
            raise ValueError("give one x y z direction per constraint cell.")
        dirs = np.asarray(self._dirs).reshape(-1, 3)
        space = self._space(mesh)
        coeffs, _ = fc.design(space, directions=list(zip(self._cells, dirs, strict=True)),
                              killing=self._killing)
        _add(surf, "design", space.field(coeffs), cells=True)
        vtkPolyData.GetData(outInfo).ShallowCopy(surf)
        return 1


@_fvf_filter("FVFStreamlines", "FVF Surface Streamlines", n_functions=False, n_basis_fields=False)
class FVFStreamlines(_FVFBase):
    """Exact flow lines of a cell vector field on the surface, for a fixed time."""

    def __init__(self) -> None:
        super().__init__()
        self._seeds, self._time = 100, 0.0

    @smproperty.xml(_VECTORS_XML.format(name="SelectField", label="Vector Field", idx=0,
                                        doc="Cell vector field to trace."))
    def SetFieldArray(self, *args):
        pass

    @smproperty.intvector(name="NumberOfSeeds", label="Number Of Seeds", default_values=100)
    @smdomain.intrange(min=1, max=5000)
    def SetNumberOfSeeds(self, n):
        self._seeds = int(n)
        self.Modified()

    @smproperty.xml("""
<DoubleVectorProperty name="Time" label="Time" command="SetTime" number_of_elements="1"
    default_values="0">
  <DoubleRangeDomain name="range" min="0"/>
  <Documentation>Flow time of each line, in both directions. 0 (the default) is automatic: the
  time in which a point at the median speed travels 10% of the bounding-box diagonal.
  </Documentation>
</DoubleVectorProperty>""")
    def SetTime(self, t):
        if not float(t) >= 0:
            raise ValueError(f"Time must be >= 0 (0: automatic), got {t}.")
        self._time = float(t)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        from vtkmodules.vtkCommonCore import vtkPoints
        from vtkmodules.vtkCommonDataModel import vtkCellArray

        surf, mesh = _surface(vtkPolyData.GetData(inInfo[0]))
        V = _vectors(surf, _array_name(self, 0), mesh)
        speed = np.linalg.norm(V, axis=1)
        t = self._time or 0.1 * mesh.bbox_diagonal / float(np.median(speed[speed > 0]))
        fl = trace.trace(mesh, V, trace.even_faces(mesh, self._seeds), time=t)
        out = vtkPolyData()
        pts = vtkPoints()
        for p in fl.points:
            pts.InsertNextPoint(*p)
        lines = vtkCellArray()
        for a, b in zip(fl.offsets[:-1], fl.offsets[1:], strict=True):
            lines.InsertNextCell(int(b - a))
            for i in range(int(a), int(b)):
                lines.InsertCellPoint(i)
        out.SetPoints(pts)
        out.SetLines(lines)
        _add(out, "speed", fl.speeds, cells=False)
        _add(out, "time", fl.times, cells=False)
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        return 1
