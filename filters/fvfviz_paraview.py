"""ParaView / VTK pipeline plugin: functional vector fields (fvfviz.core only).

Load it in ParaView with Tools → Manage Plugins → Load New (the path ``fvfviz plugin`` prints), or
``LoadPlugin(path, ns=globals())`` in pvpython/pvbatch. The filters appear under Filters → FVF:

- **FVF AKVF**: approximately Killing vector fields (cell arrays ``akvf_0`` ...), by this
  paper's method or the Killing-energy baseline; residuals in field data.
- **FVF Flow**: flow a point array along a cell vector field for a time t, or for the animation's
  time (``fvf_flow``, by characteristics: values stay in range).
- **FVF Lie Bracket**: the bracket of two cell vector fields (``lie_bracket``).
- **FVF Covariant Derivative**: ∇_A B of two cell vector fields (``covariant_derivative``).
- **FVF Symmetrize**: a point array projected on the kernel of a field's operator
  (``symmetrized``: the part invariant under the field's flow).
- **FVF Design**: a field from direction constraints at cells, zeros at points and a Killing
  term (``design``).
- **FVF Self Map**: a reflection or rotation as a point map (``self_map``) and its quality.
- **FVF Transport**: a field pushed to a second input (Target) through a correspondence (a
  point array of Target point ids), by Lemma 2.4 or by the map's differential.
- **FVF Joint Design**: fields designed on the input and on a Target together, coupled through
  a correspondence (``design`` on both outputs: port 0 the input, port 1 the Target).
- **FVF Gradient**: ∇f or N × ∇f of a point array (``gradient`` / ``rotated_gradient``).
- **FVF Singularities**: singular points and indices of a field (``singularity_index``).
- **FVF Repair**: merge close points, drop bad faces, orient, split pinch points.
- **FVF Surface Streamlines**: exact flow lines of a cell vector field on the surface.

Every filter takes any dataset (its outer surface is used) and returns its input's own points and
cells with the result arrays added (polygons are triangulated and coincident points merged only
inside; results are mapped back), reports progress (``UpdateProgress``) and raises a ValueError
naming the problem. The same classes work in plain VTK pipelines:
``alg = FVFAKVF(); alg.SetInputDataObject(polydata); alg.Update()``.

Only ``fvfviz.core`` (numpy + scipy) is used, so ParaView's own Python runs it. The fvfviz
package around (or beside) this file is imported if ``fvfviz`` is not importable.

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
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.util.vtkAlgorithm import VTKPythonAlgorithmBase
from vtkmodules.vtkCommonDataModel import vtkDataObject, vtkDataSet, vtkPolyData
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as _SDDP
from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter

from fvfviz import core as fc
from fvfviz._vtk import triangulate
from fvfviz.core import dec, trace
from fvfviz.core.cache import SpaceCache
from fvfviz.core.mesh import TriMesh
from fvfviz.core.surface import Surface, surface_from_triangles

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


def _as_polydata(data: vtkDataObject) -> vtkPolyData:
    """The input itself when it is a vtkPolyData, else the outer surface of the dataset."""
    if isinstance(data, vtkPolyData):
        return data
    if not isinstance(data, vtkDataSet):
        raise ValueError(f"the input must be a dataset with a surface, got {type(data).__name__}.")
    f = vtkDataSetSurfaceFilter()
    f.SetInputData(data)
    f.PassThroughPointIdsOn()
    f.PassThroughCellIdsOn()
    f.Update()
    out = vtkPolyData()
    out.ShallowCopy(f.GetOutput())
    return out


def _triangles(poly: vtkPolyData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points, triangles of the polygons and strips, and the cell of ``poly`` each came from."""
    if poly.GetNumberOfPoints() == 0 or poly.GetNumberOfPolys() + poly.GetNumberOfStrips() == 0:
        raise ValueError("the input has no polygons: vector fields need a surface (a point "
                         "cloud needs a surface reconstruction first, e.g. fvfviz reconstruct).")
    faces, cells = triangulate(poly)
    pts = np.asarray(dsa.WrapDataObject(poly).Points, dtype=np.float64)
    if not np.isfinite(pts).all():
        raise ValueError("some points have NaN or inf coordinates; remove or fix them.")
    return pts, faces, cells


def _surface(data: vtkDataObject) -> tuple[vtkPolyData, Surface]:
    """The output (a shallow copy of the input's surface: its own points and cells) and the
    core's surface of it, with the maps between the two numberings."""
    poly = _as_polydata(data)
    pts, faces, cells = _triangles(poly)
    surface, fixed = surface_from_triangles(pts, faces, cells, n_cells=poly.GetNumberOfCells())
    if fixed:
        import warnings

        warnings.warn(fixed, stacklevel=2)
    out = vtkPolyData()
    out.ShallowCopy(poly)
    return out, surface


def _vectors(out: vtkPolyData, name: str, surface: Surface) -> np.ndarray:
    """The cell vector array ``name`` of the output, per triangle of the core mesh, tangent."""
    arr = dsa.WrapDataObject(out).CellData[name]
    if arr is None or isinstance(arr, dsa.VTKNoneArray):
        raise ValueError(f"no cell array named {name!r}: vector fields are cell data.")
    v = np.asarray(arr, dtype=np.float64)
    if v.shape != (surface.n_cells, 3):
        raise ValueError(f"cell array {name!r} must have 3 components, got shape {v.shape}.")
    return dec.tangent_part(surface.tri, surface.face_vectors(v))[0]


def _function(out: vtkPolyData, name: str, surface: Surface, what: str) -> np.ndarray:
    """The point scalar array ``name`` at the core mesh's vertices."""
    arr = dsa.WrapDataObject(out).PointData[name]
    if arr is None or isinstance(arr, dsa.VTKNoneArray):
        raise ValueError(f"{what}: no point array named {name!r} (functions are point data).")
    f = np.asarray(arr, dtype=np.float64)
    if f.shape != (surface.n_points,):
        raise ValueError(f"{what}: {name!r} must be a point array with one component, got shape "
                         f"{f.shape}; pick a scalar array (or one component).")
    return surface.vertex_values(f)


def _array_name(alg: VTKPythonAlgorithmBase, idx: int) -> str:
    info = alg.GetInputArrayInformation(idx)
    if info is None or not info.Has(vtkDataObject.FIELD_NAME()):
        raise ValueError("select an input array.")
    return info.Get(vtkDataObject.FIELD_NAME())


def _add(out: vtkPolyData, name: str, values: np.ndarray, *, cells: bool,
         surface: Surface | None = None) -> None:
    """Add an array to the output; with ``surface``, ``values`` are per triangle (cells) or per
    vertex (points) of the core mesh and are put on the output's own cells or points."""
    if surface is not None:
        values = surface.cell_vectors(values) if cells else surface.point_values(values)
    w = dsa.WrapDataObject(out)
    (w.CellData if cells else w.PointData).append(np.ascontiguousarray(values), name)
    if cells and values.ndim == 2:
        out.GetCellData().SetActiveVectors(name)
    elif not cells and values.ndim == 1:
        out.GetPointData().SetActiveScalars(name)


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


_ENUM_XML = """
<IntVectorProperty name="{name}" label="{label}" command="{command}" number_of_elements="1"
    default_values="0">
  <EnumerationDomain name="enum">{entries}</EnumerationDomain>
  <Documentation>{doc}</Documentation>
</IntVectorProperty>"""


def _enum_xml(name: str, label: str, command: str, values: list[str], doc: str) -> str:
    entries = "".join(f'<Entry value="{i}" text="{v}"/>' for i, v in enumerate(values))
    return _ENUM_XML.format(name=name, label=label, command=command, entries=entries, doc=doc)


class _FVFBase(VTKPythonAlgorithmBase):
    """Shared plumbing: any dataset in (its surface is used), vtkPolyData out (the input's own
    points and cells, or its outer surface), bases from the cache, progress reported."""

    def __init__(self, n_inputs: int = 1, n_outputs: int = 1) -> None:
        super().__init__(nInputPorts=n_inputs, nOutputPorts=n_outputs, outputType="vtkPolyData")
        self._nf, self._nd = 100, 100
        self._basis = "gradient"

    def _space(self, mesh: TriMesh) -> fc.FVFSpace:
        """The FVF space of the current sizes, with the eigen-solve and the operator tensor
        reported through ``UpdateProgress`` (LB 0.05-0.45, basis 0.45-0.6, tensor 0.6-0.9)."""
        nf = min(self._nf, mesh.n_vertices)
        nd = min(self._nd, fc.max_basis_fields(mesh, self._basis))
        last = [0.05]
        self.UpdateProgress(last[0])

        def report(lo: float, width: float):
            def update(done: int, total: int) -> None:
                x = lo + width * done / max(total, 1)
                if x > last[0]:  # several solves in one step never move the bar back
                    last[0] = x
                    self.UpdateProgress(x)
            return update

        return _CACHE.get(mesh, n_functions=nf, n_basis_fields=nd, basis=self._basis,
                          eigen_progress=report(0.05, 0.4), basis_progress=report(0.45, 0.15),
                          chunk_progress=report(0.6, 0.3))

    def FillInputPortInformation(self, port, info):
        info.Set(self.INPUT_REQUIRED_DATA_TYPE(), "vtkDataSet")
        return 1

    def _two_fields(self, inInfo, outInfo, name: str, compute) -> int:
        """Output cell array ``name`` = the field of ``compute(space, a, b)`` (coefficients), for
        the cell vector arrays selected as input arrays 0 and 1 (coefficients ``a``, ``b``)."""
        out, surface = _surface(vtkDataObject.GetData(inInfo[0]))
        space = self._space(surface.tri)
        a, b = (space.coefficients(_vectors(out, _array_name(self, k), surface)) for k in (0, 1))
        _add(out, name, space.field(compute(space, a, b)), cells=True, surface=surface)
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        self.UpdateProgress(1.0)
        return 1


def _with_int_property(cls, name: str, label: str, attr: str, default: int, lo: int, hi: int,
                       doc: str):
    """Add an integer property setting ``self.<attr>``. ParaView reads properties from the
    class's own ``__dict__`` only, and takes the command from the setter's name, so the setter is
    named ``Set<name>`` before it is decorated and injected (not inherited)."""

    def setter(self, n):
        setattr(self, attr, int(n))
        self.Modified()

    setter.__name__ = setter.__qualname__ = f"Set{name}"
    setter = smproperty.xml(f"""
<IntVectorProperty name="{name}" label="{label}" command="Set{name}" number_of_elements="1"
    default_values="{default}">
  <IntRangeDomain name="range" min="{lo}" max="{hi}"/>
  <Documentation>{doc}</Documentation>
</IntVectorProperty>""")(setter)
    setattr(cls, f"Set{name}", setter)
    return cls


def _with_basis_property(cls):
    def setter(self, i):
        self._basis = ("gradient", "hodge")[int(i)]
        self.Modified()

    setter.__name__ = setter.__qualname__ = "SetBasis"
    setter = smproperty.xml(_enum_xml(
        "Basis", "Vector Field Basis", "SetBasis", ["gradient", "hodge"],
        "gradient: gradients and rotated gradients of Laplace-Beltrami eigenfunctions plus the "
        "harmonic fields (fast); hodge: eigenfields of the 1-form Hodge Laplacian (the "
        "paper's)."))(setter)
    cls.SetBasis = setter
    return cls


def _original(obj):
    """The object under ParaView's decorator wrappers (they wrap classes too)."""
    while hasattr(obj, "_pv_original_func"):
        obj = obj._pv_original_func
    return obj


def _in_definition_order(cls):
    """Show the properties in the order they are defined (the filter's own first, then the basis
    sizes): ParaView sorts the properties of methods by name, but keeps those of the class in
    order, so each method's property moves to the class. The class docstring becomes the
    filter's documentation."""
    from xml.sax.saxutils import escape, quoteattr

    klass = _original(cls)
    xmls = list(klass.__dict__.get("_pvsm_property_xmls", []))
    doc = " ".join((klass.__doc__ or "").split())
    if doc:  # the filter's description (ParaView's help and the menu's tooltip)
        short = doc.split(". ")[0].rstrip(".") + "."
        xmls.insert(0, f"<Documentation short_help={quoteattr(short)} "
                       f"long_help={quoteattr(short)}>{escape(doc)}</Documentation>")
    for value in list(klass.__dict__.values()):
        for f in {id(value): value, id(_original(value)): _original(value)}.values():
            if not isinstance(f, type) and "_pvsm_property_xmls" in getattr(f, "__dict__", {}):
                if f is _original(value):
                    xmls += f.__dict__["_pvsm_property_xmls"]
                del f.__dict__["_pvsm_property_xmls"]
    klass._pvsm_property_xmls = xmls
    return cls


def _fvf_filter(name: str, label: str, *, n_functions: bool = True,
                n_basis_fields: bool = True, data_types: tuple[str, ...] = ("vtkDataSet",),
                keep_input_visible: bool = False, second_input: str | None = None):
    """The decorators every FVF filter shares: proxy, menu, a dataset input (and a second one
    named ``second_input``), N_f / N_D."""

    def deco(cls):
        if n_functions:
            cls = _with_int_property(
                cls, "NumberOfFunctions", "Number Of Functions", "_nf", 100, 4, 500,
                "How many Laplace-Beltrami eigenfunctions the operators act on (N_f).")
        if n_basis_fields:
            cls = _with_int_property(
                cls, "NumberOfBasisFields", "Number Of Basis Fields", "_nd", 100, 2, 500,
                "How many basis vector fields represent a field (the paper's N_D).")
            cls = _with_basis_property(cls)
        if second_input is not None:
            cls = smdomain.datatype(dataTypes=list(data_types),
                                    composite_data_supported=False)(cls)
            cls = smproperty.input(name=second_input, port_index=1)(cls)
        cls = smdomain.datatype(dataTypes=list(data_types), composite_data_supported=False)(cls)
        cls = smproperty.input(name="Input", port_index=0)(cls)
        cls = _in_definition_order(cls)
        cls = smhint.xml('<ShowInMenu category="FVF"/>')(cls)
        if keep_input_visible:  # lines drawn on the surface: Apply must not hide the surface
            cls = smhint.xml('<Visibility replace_input="0"/>')(cls)
        return smproxy.filter(name=name, label=label)(cls)

    return deco


@_fvf_filter("FVFAKVF", "FVF AKVF")
class FVFAKVF(_FVFBase):
    """Approximately Killing vector fields (cell arrays akvf_0 ...), residuals in field data."""

    def __init__(self) -> None:
        super().__init__()
        self._n = 1
        self._method = "fvf"

    @smproperty.xml("""
<IntVectorProperty name="NumberOfFields" label="Number Of Fields" command="SetNumberOfFields"
    number_of_elements="1" default_values="1">
  <IntRangeDomain name="range" min="1" max="20"/>
  <Documentation>How many fields, in order of their Killing residual.</Documentation>
</IntVectorProperty>""")
    def SetNumberOfFields(self, n):
        self._n = int(n)
        self.Modified()

    @smproperty.xml(_enum_xml(
        "Method", "Method", "SetMethod", ["fvf", "killing_energy"],
        "fvf: the operators that commute best with the Laplacian (this paper); killing_energy: "
        "the smallest eigen-1-forms of the discrete Killing energy (Ben-Chen et al. 2010)."))
    def SetMethod(self, i):
        self._method = ("fvf", "killing_energy")[int(i)]
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        out, surface = _surface(vtkDataObject.GetData(inInfo[0]))
        mesh = surface.tri
        if self._method == "killing_energy":
            self.UpdateProgress(0.1)
            fields, res = fc.killing_baseline(mesh, self._n)
        else:
            space = self._space(mesh)
            coeffs, res = fc.akvf(space, min(self._n, space.n_basis_fields))
            fields = np.stack([space.field(c) for c in coeffs])
        for k, V in enumerate(fields):
            _add(out, f"akvf_{k}", V, cells=True, surface=surface)
        out.GetCellData().SetActiveVectors("akvf_0")
        dsa.WrapDataObject(out).FieldData.append(np.asarray(res), "akvf_residuals")
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        self.UpdateProgress(1.0)
        return 1


@_fvf_filter("FVFFlow", "FVF Flow")
class FVFFlow(_FVFBase):
    """Flow of a point scalar along a cell vector field, f ∘ Φ^t: every point follows its exact
    flow line and takes the interpolated value there (stable: values stay in range). With Use
    Animation Time, t is the animation's time (from 0 to End Time)."""

    def __init__(self) -> None:
        super().__init__()
        self._t, self._animate, self._t_end = 1.0, 0, 5.0
        self._method = "trace"

    @smproperty.xml(_SCALARS_XML.format(name="SelectFunction", label="Function", idx=0,
                                        doc="Point scalar array to flow."))
    def SetFunctionArray(self, *args):
        pass

    @smproperty.xml(_VECTORS_XML.format(name="SelectField", label="Vector Field", idx=1,
                                        doc="Cell vector field to flow along."))
    def SetFieldArray(self, *args):
        pass

    @smproperty.xml("""
<DoubleVectorProperty name="Time" label="Time" command="SetTime" number_of_elements="1"
    default_values="1.0">
  <Documentation>Flow time t (negative: backwards), when the animation time is not used.
  </Documentation>
</DoubleVectorProperty>""")
    def SetTime(self, t):
        self._t = float(t)
        self.Modified()

    @smproperty.xml("""
<IntVectorProperty name="UseAnimationTime" label="Use Animation Time" command="SetUseAnimationTime"
    number_of_elements="1" default_values="0">
  <BooleanDomain name="bool"/>
  <Documentation>Flow for the animation's current time (the filter then offers times from 0 to
  End Time to the animation), instead of Time.</Documentation>
</IntVectorProperty>""")
    def SetUseAnimationTime(self, on):
        self._animate = int(on)
        self.Modified()

    @smproperty.xml("""
<DoubleVectorProperty name="EndTime" label="End Time" command="SetEndTime" number_of_elements="1"
    default_values="5.0">
  <DoubleRangeDomain name="range" min="0"/>
  <Documentation>The last time offered to the animation (with Use Animation Time).</Documentation>
</DoubleVectorProperty>""")
    def SetEndTime(self, t):
        if not float(t) > 0:
            raise ValueError(f"End Time must be > 0, got {t}.")
        self._t_end = float(t)
        self.Modified()

    @smproperty.xml(_enum_xml(
        "Method", "Method", "SetMethod", ["trace", "spectral"],
        "trace: every point follows its exact flow line (stable for any field, values stay in "
        "range); spectral: exp(t D_V) f in the Laplace-Beltrami basis (exact for Killing fields "
        "resolved by the basis; other fields leave the basis' span)."))
    def SetMethod(self, i):
        self._method = ("trace", "spectral")[int(i)]
        self.Modified()

    def RequestInformation(self, request, inInfo, outInfo):
        info = outInfo.GetInformationObject(0)
        if self._animate:
            steps = np.linspace(0.0, self._t_end, 51)
            info.Set(_SDDP.TIME_STEPS(), steps, steps.size)
            info.Set(_SDDP.TIME_RANGE(), [0.0, self._t_end], 2)
        else:
            info.Remove(_SDDP.TIME_STEPS())
            info.Remove(_SDDP.TIME_RANGE())
        return 1

    def RequestData(self, request, inInfo, outInfo):
        out, surface = _surface(vtkDataObject.GetData(inInfo[0]))
        f = _function(out, _array_name(self, 0), surface, "Function")
        V = _vectors(out, _array_name(self, 1), surface)
        t = self._t
        info = outInfo.GetInformationObject(0)
        if self._animate and info.Has(_SDDP.UPDATE_TIME_STEP()):
            t = float(info.Get(_SDDP.UPDATE_TIME_STEP()))
        self.UpdateProgress(0.1)
        if self._method == "spectral":
            space = self._space(surface.tri)
            vals = fc.flow(space.lb, space.operator(space.coefficients(V)), f, t)
        else:
            vals, _ = fc.flow_trace(surface.tri, V, f, t)
        _add(out, "fvf_flow", vals, cells=False, surface=surface)
        dsa.WrapDataObject(out).FieldData.append(np.array([t]), "fvf_flow_time")
        result = vtkPolyData.GetData(outInfo)
        result.ShallowCopy(out)
        if self._animate:
            result.GetInformation().Set(vtkDataObject.DATA_TIME_STEP(), t)
        self.UpdateProgress(1.0)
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


@_fvf_filter("FVFSymmetrize", "FVF Symmetrize")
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
        out, surface = _surface(vtkDataObject.GetData(inInfo[0]))
        f = _function(out, _array_name(self, 0), surface, "Function")
        space = self._space(surface.tri)
        D = space.operator(space.coefficients(_vectors(out, _array_name(self, 1), surface)))
        f_sym, _ = fc.symmetrize(space.lb, D, f, tol=self._tol)
        _add(out, "symmetrized", f_sym, cells=False, surface=surface)
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        self.UpdateProgress(1.0)
        return 1


def _ids(text: str | None, what: str) -> list[int]:
    if text is None:  # ParaView passes an empty string property as None
        return []
    try:
        return [int(c) for c in str(text).replace(",", " ").split()]
    except ValueError:
        raise ValueError(f"{what}: give whole numbers separated by spaces, got {text!r}.") from None


def _directions(surface: Surface, cells: list[int], dirs: list[float]) -> list[tuple[int, np.ndarray]]:
    """``(face, direction)`` design constraints from the Constraint Cells (ids of the input's
    cells) and Constraint Directions (x y z per cell) properties."""
    if len(dirs) != 3 * len(cells):
        raise ValueError(f"give one x y z direction per constraint cell: {len(cells)} cells, "
                         f"{len(dirs)} numbers.")
    faces_of = {int(c): np.flatnonzero(surface.face_to_cell == c) for c in cells}
    missing = [c for c, f in faces_of.items() if f.size == 0]
    if missing:
        raise ValueError(f"Constraint Cells {missing} are not polygons of the input "
                         f"(cells are 0..{surface.n_cells - 1}).")
    return [(int(faces_of[int(c)][0]), d)
            for c, d in zip(cells, np.asarray(dirs, float).reshape(-1, 3), strict=True)]


def _parse_directions(text: str | None) -> list[float]:
    try:
        return [float(x) for x in str(text or "").replace(",", " ").split()]
    except ValueError:
        raise ValueError(f"Constraint Directions: give numbers, got {text!r}.") from None


def _correspondence(alg: VTKPythonAlgorithmBase, idx: int, src_out: vtkPolyData, src: Surface,
                    tgt: Surface) -> np.ndarray:
    """The vertex map ``src -> tgt`` of the point array selected as input array ``idx``: for
    each input point, the id of the Target point it maps to."""
    name = _array_name(alg, idx)
    arr = dsa.WrapDataObject(src_out).PointData[name]
    if arr is None or isinstance(arr, dsa.VTKNoneArray) or np.shape(arr) != (src.n_points,):
        raise ValueError(f"Correspondence: {name!r} must be a point array of the input with "
                         "one Target point id per point.")
    ids = np.asarray(arr)
    if not np.array_equal(ids, np.round(ids)):  # VTK arrays of ids are often float
        raise ValueError(f"Correspondence: {name!r} must hold whole Target point ids.")
    return src.vertex_map(tgt, ids.astype(np.int64), name=f"Correspondence {name!r}")


_CELLS_XML = """
<StringVectorProperty name="ConstraintCells" label="Constraint Cells"
    command="SetConstraintCells" number_of_elements="1" default_values="0">
  <Documentation>Cell ids of the input (separated by spaces) where the field's direction is
  prescribed.</Documentation>
</StringVectorProperty>"""

_DIRECTIONS_XML = """
<StringVectorProperty name="ConstraintDirections" label="Constraint Directions"
    command="SetConstraintDirections" number_of_elements="1" default_values="1 0 0">
  <Documentation>One x y z direction per constraint cell (projected on the cell).
  </Documentation>
</StringVectorProperty>"""

_KILLING_XML = """
<DoubleVectorProperty name="KillingWeight" label="Killing Weight" command="SetKillingWeight"
    number_of_elements="1" default_values="1.0">
  <DoubleRangeDomain name="range" min="0"/>
  <Documentation>Weight of the term that makes the field nearly Killing (0: none).
  </Documentation>
</DoubleVectorProperty>"""


@_fvf_filter("FVFDesign", "FVF Design")
class FVFDesign(_FVFBase):
    """A field from direction constraints at cells, zeros and singularities at points, a Killing
    term and a symmetry (or anti-symmetry) under a reflection or rotation."""

    def __init__(self) -> None:
        super().__init__()
        self._cells: list[int] = [0]
        self._dirs: list[float] = [1.0, 0.0, 0.0]
        self._zeros: list[int] = []
        self._sing_points: list[int] = []
        self._sing_kinds: list[str] = []
        self._killing = 1.0
        self._sym = "none"
        self._sym_vec, self._sym_angle, self._sym_weight = [1.0, 0.0, 0.0], 180.0, 1.0

    @smproperty.xml(_CELLS_XML)
    def SetConstraintCells(self, text):
        self._cells = _ids(text, "Constraint Cells")
        self.Modified()

    @smproperty.xml(_DIRECTIONS_XML)
    def SetConstraintDirections(self, text):
        self._dirs = _parse_directions(text)
        self.Modified()

    @smproperty.xml("""
<StringVectorProperty name="ZeroPoints" label="Zero Points" command="SetZeroPoints"
    number_of_elements="1" default_values="">
  <Documentation>Point ids (separated by spaces) where the field vanishes.</Documentation>
</StringVectorProperty>""")
    def SetZeroPoints(self, text):
        self._zeros = _ids(text, "Zero Points")
        self.Modified()

    @smproperty.xml("""
<StringVectorProperty name="SingularityPoints" label="Singularity Points"
    command="SetSingularityPoints" number_of_elements="1" default_values="">
  <Documentation>Point ids (separated by spaces) where the field has a prescribed singularity.
  </Documentation>
</StringVectorProperty>""")
    def SetSingularityPoints(self, text):
        self._sing_points = _ids(text, "Singularity Points")
        self.Modified()

    @smproperty.xml("""
<StringVectorProperty name="SingularityKinds" label="Singularity Kinds"
    command="SetSingularityKinds" number_of_elements="1" default_values="">
  <Documentation>One kind per singularity point: source, sink, vortex, clockwise_vortex (index
  +1) or saddle (index -1).</Documentation>
</StringVectorProperty>""")
    def SetSingularityKinds(self, text):
        self._sing_kinds = [k.replace("_", " ") for k in str(text or "").replace(",", " ").split()]
        self.Modified()

    @smproperty.xml(_enum_xml(
        "Symmetry", "Symmetry", "SetSymmetry",
        ["none", "symmetric under reflection", "symmetric under rotation",
         "anti-symmetric under reflection", "anti-symmetric under rotation"],
        "A term making the field commute (symmetric) or anti-commute with a self-map of the "
        "surface: the reflection in the plane with normal Symmetry Direction, or the rotation "
        "about that axis by Symmetry Angle (both through the centroid)."))
    def SetSymmetry(self, i):
        self._sym = ("none", "sym reflection", "sym rotation", "anti reflection",
                     "anti rotation")[int(i)]
        self.Modified()

    @smproperty.doublevector(name="SymmetryDirection", label="Symmetry Direction",
                             default_values=[1.0, 0.0, 0.0])
    def SetSymmetryDirection(self, x, y, z):
        self._sym_vec = [float(x), float(y), float(z)]
        self.Modified()

    @smproperty.doublevector(name="SymmetryAngle", label="Symmetry Angle",
                             default_values=180.0)
    def SetSymmetryAngle(self, a):
        self._sym_angle = float(a)
        self.Modified()

    @smproperty.doublevector(name="SymmetryWeight", label="Symmetry Weight", default_values=1.0)
    def SetSymmetryWeight(self, w):
        if not float(w) >= 0:
            raise ValueError(f"Symmetry Weight must be >= 0, got {w}.")
        self._sym_weight = float(w)
        self.Modified()

    @smproperty.xml(_KILLING_XML)
    def SetKillingWeight(self, w):
        self._killing = float(w)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        out, surface = _surface(vtkDataObject.GetData(inInfo[0]))
        directions = _directions(surface, self._cells, self._dirs)
        zeros = []
        for p in self._zeros:
            if not 0 <= p < surface.n_points or surface.point_to_vertex[p] < 0:
                raise ValueError(f"Zero Points: point {p} is not a vertex of the surface.")
            zeros.append(int(surface.point_to_vertex[p]))
        if len(self._sing_kinds) != len(self._sing_points):
            raise ValueError(f"give one Singularity Kind per Singularity Point: "
                             f"{len(self._sing_points)} points, {len(self._sing_kinds)} kinds.")
        sings = []
        for p, kind in zip(self._sing_points, self._sing_kinds, strict=True):
            if not 0 <= p < surface.n_points or surface.point_to_vertex[p] < 0:
                raise ValueError(f"Singularity Points: point {p} is not a vertex of the surface.")
            sings.append((int(surface.point_to_vertex[p]), kind))
        space = self._space(surface.tri)
        sym: dict = {}
        if self._sym != "none":
            kind, how = self._sym.split()
            kw = ({"reflection_normal": self._sym_vec} if how == "reflection" else
                  {"rotation_axis": self._sym_vec, "angle": np.radians(self._sym_angle)})
            fmap = fc.self_map(surface.tri, space.lb, **kw).fmap
            sym = {"symmetries" if kind == "sym" else "antisymmetries": [(fmap, self._sym_weight)]}
        coeffs, _ = fc.design(space, directions=directions, zeros=zeros, singularities=sings,
                              killing=self._killing, **sym)
        _add(out, "design", space.field(coeffs), cells=True, surface=surface)
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        self.UpdateProgress(1.0)
        return 1


@_fvf_filter("FVFSelfMap", "FVF Self Map", n_basis_fields=False)
class FVFSelfMap(_FVFBase):
    """A reflection or rotation of the surface as a point map (point array self_map: the point
    each point's image lands on), with its quality in field data."""

    def __init__(self) -> None:
        super().__init__()
        self._kind, self._vec, self._angle = "reflection", [1.0, 0.0, 0.0], 180.0

    @smproperty.xml(_enum_xml("Kind", "Kind", "SetKind", ["reflection", "rotation"],
                              "reflection: mirror in the plane with normal Direction; rotation: "
                              "about the axis Direction by Angle."))
    def SetKind(self, i):
        self._kind = ("reflection", "rotation")[int(i)]
        self.Modified()

    @smproperty.doublevector(name="Direction", label="Direction",
                             default_values=[1.0, 0.0, 0.0])
    def SetDirection(self, x, y, z):
        self._vec = [float(x), float(y), float(z)]
        self.Modified()

    @smproperty.doublevector(name="Angle", label="Angle", default_values=180.0)
    def SetAngle(self, a):
        self._angle = float(a)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        out, surface = _surface(vtkDataObject.GetData(inInfo[0]))
        mesh = surface.tri
        lb = _CACHE.lb(mesh, min(self._nf, mesh.n_vertices))
        kw = ({"reflection_normal": self._vec} if self._kind == "reflection" else
              {"rotation_axis": self._vec, "angle": np.radians(self._angle)})
        sm_ = fc.self_map(mesh, lb, **kw)
        # the image's vertex, in the input's points
        _add(out, "self_map", surface.point_values(surface.vertex_to_point[sm_.p2p], fill=-1),
             cells=False)
        fd = dsa.WrapDataObject(out).FieldData
        fd.append(np.array([sm_.mean_distance]), "self_map_mean_distance")
        fd.append(np.array([sm_.orthogonality_error]), "self_map_orthogonality_error")
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        self.UpdateProgress(1.0)
        return 1


@_fvf_filter("FVFRepair", "FVF Repair", n_functions=False, n_basis_fields=False)
class FVFRepair(_FVFBase):
    """Repair a surface for the FVF filters: merge close points, drop degenerate, duplicate and
    non-manifold-edge faces, orient, split pinch points. The output has new points and cells;
    fvf_input_point / fvf_input_cell say where each came from, and the input's arrays follow."""

    def __init__(self) -> None:
        super().__init__()
        self._tol, self._orient, self._split = 1e-9, 1, 1

    @smproperty.xml("""
<DoubleVectorProperty name="MergeTolerance" label="Merge Tolerance" command="SetMergeTolerance"
    number_of_elements="1" default_values="1e-9">
  <DoubleRangeDomain name="range" min="0" max="0.01"/>
  <Documentation>Merge points closer than this fraction of the bounding-box diagonal.
  </Documentation>
</DoubleVectorProperty>""")
    def SetMergeTolerance(self, t):
        if not 0 <= float(t) <= 0.01:
            raise ValueError(f"Merge Tolerance is a fraction of the bounding-box diagonal in "
                             f"[0, 0.01], got {t}.")
        self._tol = float(t)
        self.Modified()

    @smproperty.xml("""
<IntVectorProperty name="Orient" label="Orient" command="SetOrient" number_of_elements="1"
    default_values="1">
  <BooleanDomain name="bool"/>
  <Documentation>Orient the faces of each piece consistently.</Documentation>
</IntVectorProperty>""")
    def SetOrient(self, on):
        self._orient = int(on)
        self.Modified()

    @smproperty.xml("""
<IntVectorProperty name="SplitNonmanifold" label="Split Pinch Points" command="SetSplitNonmanifold"
    number_of_elements="1" default_values="1">
  <BooleanDomain name="bool"/>
  <Documentation>Split points where separate fans of faces meet.</Documentation>
</IntVectorProperty>""")
    def SetSplitNonmanifold(self, on):
        self._split = int(on)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        from vtkmodules.vtkCommonCore import vtkPoints, vtkStringArray
        from vtkmodules.vtkCommonDataModel import vtkCellArray

        poly = _as_polydata(vtkDataObject.GetData(inInfo[0]))
        pts, faces, cells = _triangles(poly)
        v, f, rep = fc.repair_mesh(pts, faces, merge_tolerance=self._tol,
                                   orient=bool(self._orient), split_nonmanifold=bool(self._split))
        if f.shape[0] == 0:
            raise ValueError(f"repair removed every face ({rep.summary()}).")
        out = vtkPolyData()
        points = vtkPoints()
        points.SetData(numpy_to_vtk(np.ascontiguousarray(v), deep=True))
        out.SetPoints(points)
        polys = vtkCellArray()
        offsets = numpy_to_vtk(np.arange(0, 3 * f.shape[0] + 1, 3, dtype=np.int64), deep=True)
        conn = numpy_to_vtk(np.ascontiguousarray(f.ravel(), dtype=np.int64), deep=True)
        polys.SetData(offsets, conn)
        out.SetPolys(polys)
        src = dsa.WrapDataObject(poly)
        in_point, in_cell = rep.vertex_to_input, cells[rep.face_to_input]
        for data, index, on_cells in ((src.PointData, in_point, False),
                                      (src.CellData, in_cell, True)):
            for name in data.keys():
                arr = data[name]
                if isinstance(arr, dsa.VTKNoneArray):  # string arrays are not carried over
                    continue
                _add(out, name, np.asarray(arr)[index], cells=on_cells)
        _add(out, "fvf_input_point", in_point, cells=False)
        _add(out, "fvf_input_cell", in_cell, cells=True)
        summary = vtkStringArray()
        summary.SetName("fvf_repair_summary")
        summary.InsertNextValue(rep.summary())
        out.GetFieldData().AddArray(summary)
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        return 1


@_fvf_filter("FVFTransport", "FVF Transport", second_input="Target")
class FVFTransport(_FVFBase):
    """Push a cell vector field from the input to the Target mesh through a point-to-point
    correspondence (Lemma 2.4, by the field's Hodge potentials; or the map's differential)."""

    def __init__(self) -> None:
        super().__init__(n_inputs=2)
        self._nf = 200
        self._method = "functional"

    @smproperty.xml(_VECTORS_XML.format(name="SelectField", label="Vector Field", idx=0,
                                        doc="Cell vector field of the input to transport."))
    def SetFieldArray(self, *args):
        pass

    @smproperty.xml(_SCALARS_XML.format(name="SelectCorrespondence", label="Correspondence",
                                        idx=1, doc="Point array of the input: for each point, "
                                        "the id of the Target point it maps to."))
    def SetCorrespondenceArray(self, *args):
        pass

    @smproperty.xml(_enum_xml(
        "Method", "Method", "SetMethod", ["functional", "operator", "differential"],
        "functional: Lemma 2.4 through the field's Hodge potentials, moved by the functional "
        "map; operator: the paper's literal fit of the target's operators (ill-posed on real "
        "maps); differential: the map's piecewise-affine differential (the baseline)."))
    def SetMethod(self, i):
        self._method = ("functional", "operator", "differential")[int(i)]
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        src_out, src = _surface(vtkDataObject.GetData(inInfo[0]))
        tgt_out, tgt = _surface(vtkDataObject.GetData(inInfo[1]))
        V = _vectors(src_out, _array_name(self, 0), src)
        p2p = _correspondence(self, 1, src_out, src, tgt)
        if self._method == "differential":
            W = fc.differential_transport(src.tri, tgt.tri, V, p2p)
        else:
            nd = min(self._nd, fc.max_basis_fields(src.tri, self._basis),
                     fc.max_basis_fields(tgt.tri, self._basis))
            spaces = [_CACHE.get(m.tri, n_functions=min(self._nf, m.tri.n_vertices),
                                 n_basis_fields=nd, basis=self._basis) for m in (src, tgt)]
            self.UpdateProgress(0.8)
            res = fc.transport(*spaces, V, p2p, method="potentials"
                               if self._method == "functional" else "operator")
            W = res.field
            fd = dsa.WrapDataObject(tgt_out).FieldData
            fd.append(np.array([res.quality.distortion]), "transported_map_distortion")
            fd.append(np.array([res.quality.coverage]), "transported_map_coverage")
        _add(tgt_out, "transported", W, cells=True, surface=tgt)
        vtkPolyData.GetData(outInfo).ShallowCopy(tgt_out)
        self.UpdateProgress(1.0)
        return 1


@_fvf_filter("FVFJointDesign", "FVF Joint Design", second_input="Target")
class FVFJointDesign(_FVFBase):
    """Design a field on the input and one on the Target together (paper Section 5.3, Fig. 12):
    directions prescribed at cells of the input, a Killing term on both, and a coupling that
    makes the two fields correspond through a point-to-point map (their operators commute with
    its functional map), so the Target's field follows the input's constraints. Output port 0:
    the input with cell array design; port 1: the Target with design."""

    def __init__(self) -> None:
        super().__init__(n_inputs=2, n_outputs=2)
        self._cells: list[int] = [0]
        self._dirs: list[float] = [1.0, 0.0, 0.0]
        self._killing, self._coupling = 1.0, 1.0

    @smproperty.xml(_SCALARS_XML.format(name="SelectCorrespondence", label="Correspondence",
                                        idx=0, doc="Point array of the input: for each point, "
                                        "the id of the Target point it maps to."))
    def SetCorrespondenceArray(self, *args):
        pass

    @smproperty.xml(_CELLS_XML)
    def SetConstraintCells(self, text):
        self._cells = _ids(text, "Constraint Cells")
        self.Modified()

    @smproperty.xml(_DIRECTIONS_XML)
    def SetConstraintDirections(self, text):
        self._dirs = _parse_directions(text)
        self.Modified()

    @smproperty.xml(_KILLING_XML)
    def SetKillingWeight(self, w):
        self._killing = float(w)
        self.Modified()

    @smproperty.xml("""
<DoubleVectorProperty name="CouplingWeight" label="Coupling Weight" command="SetCouplingWeight"
    number_of_elements="1" default_values="1.0">
  <DoubleRangeDomain name="range" min="0"/>
  <Documentation>Weight of the term that makes the Target's field the image of the input's
  through the correspondence (0: two independent designs).</Documentation>
</DoubleVectorProperty>""")
    def SetCouplingWeight(self, w):
        if not float(w) >= 0:
            raise ValueError(f"Coupling Weight must be >= 0, got {w}.")
        self._coupling = float(w)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        outs, surfaces = zip(*(_surface(vtkDataObject.GetData(inInfo[k])) for k in (0, 1)),
                             strict=True)
        directions = _directions(surfaces[0], self._cells, self._dirs)
        p2p = _correspondence(self, 0, outs[0], surfaces[0], surfaces[1])
        nd = min(self._nd, *(fc.max_basis_fields(m.tri, self._basis) for m in surfaces))
        spaces = [_CACHE.get(m.tri, n_functions=min(self._nf, m.tri.n_vertices),
                             n_basis_fields=nd, basis=self._basis) for m in surfaces]
        self.UpdateProgress(0.8)
        C = fc.fmap_from_p2p(spaces[0].lb, spaces[1].lb, p2p)  # coefficients on 1 -> on 0
        coeffs, _ = fc.joint_design(
            spaces, [{"directions": directions, "killing": self._killing},
                     {"killing": self._killing}], [(1, 0, C, self._coupling)])
        for port, (out, surface, space, c) in enumerate(zip(outs, surfaces, spaces, coeffs,
                                                            strict=True)):
            _add(out, "design", space.field(c), cells=True, surface=surface)
            vtkPolyData.GetData(outInfo, port).ShallowCopy(out)
        self.UpdateProgress(1.0)
        return 1


@_fvf_filter("FVFGradient", "FVF Gradient", n_functions=False, n_basis_fields=False)
class FVFGradient(_FVFBase):
    """The gradient of a point scalar as cell vectors (gradient), or N × ∇f (rotated_gradient:
    along the level sets)."""

    def __init__(self) -> None:
        super().__init__()
        self._rotated = 0

    @smproperty.xml(_SCALARS_XML.format(name="SelectFunction", label="Function", idx=0,
                                        doc="Point scalar array."))
    def SetFunctionArray(self, *args):
        pass

    @smproperty.xml("""
<IntVectorProperty name="Rotated" label="Rotated (N x grad f)" command="SetRotated"
    number_of_elements="1" default_values="0">
  <BooleanDomain name="bool"/>
  <Documentation>The rotated gradient N × ∇f, tangent to the level sets.</Documentation>
</IntVectorProperty>""")
    def SetRotated(self, on):
        self._rotated = int(on)
        self.Modified()

    def RequestData(self, request, inInfo, outInfo):
        out, surface = _surface(vtkDataObject.GetData(inInfo[0]))
        g = dec.gradient(surface.tri, _function(out, _array_name(self, 0), surface, "Function"))
        if self._rotated:
            g = dec.rotate_field(surface.tri, g)
        _add(out, "rotated_gradient" if self._rotated else "gradient", g, cells=True,
             surface=surface)
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        return 1


@_fvf_filter("FVFSingularities", "FVF Singularities", n_functions=False, n_basis_fields=False)
class FVFSingularities(_FVFBase):
    """Singular points of a cell vector field and their indices (point array
    singularity_index; on a closed surface they sum to the Euler characteristic)."""

    @smproperty.xml(_VECTORS_XML.format(name="SelectField", label="Vector Field", idx=0,
                                        doc="Cell vector field."))
    def SetFieldArray(self, *args):
        pass

    def RequestData(self, request, inInfo, outInfo):
        out, surface = _surface(vtkDataObject.GetData(inInfo[0]))
        res = fc.singularities.singularities(surface.tri, _vectors(out, _array_name(self, 0),
                                                                   surface))
        _add(out, "singularity_index", surface.point_values(res.index, fill=0), cells=False)
        dsa.WrapDataObject(out).FieldData.append(np.array([res.total]), "singularity_index_total")
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        return 1


@_fvf_filter("FVFStreamlines", "FVF Surface Streamlines", n_functions=False, n_basis_fields=False,
             keep_input_visible=True, second_input="Seeds")
class FVFStreamlines(_FVFBase):
    """Exact flow lines of a cell vector field on the surface, for a fixed time; seeded evenly,
    or at the points of an optional Seeds input (snapped to the surface)."""

    def __init__(self) -> None:
        super().__init__(n_inputs=2)
        self._seeds, self._time = 100, 0.0

    def FillInputPortInformation(self, port, info):
        info.Set(self.INPUT_REQUIRED_DATA_TYPE(), "vtkDataSet")
        if port == 1:
            info.Set(self.INPUT_IS_OPTIONAL(), 1)
        return 1

    @smproperty.xml(_VECTORS_XML.format(name="SelectField", label="Vector Field", idx=0,
                                        doc="Cell vector field to trace."))
    def SetFieldArray(self, *args):
        pass

    @smproperty.xml("""
<IntVectorProperty name="NumberOfSeeds" label="Number Of Seeds" command="SetNumberOfSeeds"
    number_of_elements="1" default_values="100">
  <IntRangeDomain name="range" min="1" max="5000"/>
  <Documentation>Lines, seeded evenly over the surface (unless a Seeds input is given).
  </Documentation>
</IntVectorProperty>""")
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

        surf, surface = _surface(vtkDataObject.GetData(inInfo[0]))
        mesh = surface.tri
        V = _vectors(surf, _array_name(self, 0), surface)
        speed = np.linalg.norm(V, axis=1)
        if not (speed > 0).any():
            raise ValueError("the vector field is zero everywhere: there are no lines to trace.")
        t = self._time or 0.1 * mesh.bbox_diagonal / float(np.median(speed[speed > 0]))
        seeds = (vtkDataSet.GetData(inInfo[1]) if len(inInfo) > 1
                 and inInfo[1].GetNumberOfInformationObjects() else None)
        if seeds is not None and seeds.GetNumberOfPoints():
            at = np.asarray(dsa.WrapDataObject(seeds).Points, dtype=np.float64)
            faces, bary = trace.seed_points(mesh, at)
            fl = trace.trace(mesh, V, faces, bary, time=t)
        else:
            fl = trace.trace(mesh, V, trace.even_faces(mesh, self._seeds), time=t)
        out = vtkPolyData()
        pts = vtkPoints()
        pts.SetData(numpy_to_vtk(np.ascontiguousarray(fl.points, dtype=np.float64), deep=True))
        lines = vtkCellArray()
        lines.SetData(numpy_to_vtk(np.asarray(fl.offsets, dtype=np.int64), deep=True),
                      numpy_to_vtk(np.arange(len(fl.points), dtype=np.int64), deep=True))
        out.SetPoints(pts)
        out.SetLines(lines)
        _add(out, "speed", fl.speeds, cells=False)
        _add(out, "time", fl.times, cells=False)
        vtkPolyData.GetData(outInfo).ShallowCopy(out)
        return 1
