"""ParaView / VTK pipeline plugin: functional vector fields, a thin adapter over ``fvfviz.ops``.

Load it in ParaView with Tools → Manage Plugins → Load New (the path ``fvfviz plugin`` prints), or
``LoadPlugin(path, ns=globals())`` in pvpython/pvbatch. The filters appear under Filters → FVF:

- **FVF AKVF**: approximately Killing vector fields (cell arrays ``akvf_0`` ...), by this
  paper's method or the Killing-energy baseline; residuals in field data.
- **FVF Flow**: flow a point array along a cell vector field for a time t, or for the animation's
  time (``fvf_flow``).
- **FVF Lie Bracket**: the bracket of two cell vector fields (``lie_bracket``).
- **FVF Covariant Derivative**: ∇_A B of two cell vector fields (``covariant_derivative``).
- **FVF Symmetrize**: a point array projected on the kernel of a field's operator
  (``symmetrized``: the part invariant under the field's flow).
- **FVF Design**: a field from direction constraints at cells, zeros and singularities at
  points, a Killing term and a symmetry (``design``).
- **FVF Self Map**: a reflection or rotation as a point map (``self_map``) and its quality.
- **FVF Transport**: a field pushed to a second input (Target) through a correspondence (a
  point array of Target point ids), by Lemma 2.4 or by the map's differential.
- **FVF Joint Design**: fields designed on the input and on a Target together, coupled through
  a correspondence (``design`` on both outputs: port 0 the input, port 1 the Target).
- **FVF Gradient**: ∇f or N × ∇f of a point array (``gradient`` / ``rotated_gradient``).
- **FVF Singularities**: singular points and indices of a field (``singularity_index``).
- **FVF Hodge Decomposition**: V = ∇u + N × ∇v + h (``hodge_gradient``, ``hodge_cogradient``,
  ``hodge_harmonic``; potentials ``hodge_u``, ``hodge_v``).
- **FVF Topology**: critical points (vertices: ``kind``, ``index``, ``eigenvalues``) and the
  separatrices of the saddles (lines: ``saddle``, ``direction``, ``end_kind``), a new output.
- **FVF Repair**: merge close points, drop bad faces, orient, split pinch points.
- **FVF Surface Streamlines**: exact flow lines of a cell vector field on the surface.

Every filter but Repair and Surface Streamlines runs the operation of the same name in
:mod:`fvfviz.ops` (``FVF Lie Bracket`` is ``ops.get("lie_bracket")``), which owns its checks,
defaults, method choice, warnings and output names, exactly as the PyVista filters do: the
plugin makes the input into a core :class:`~fvfviz.core.surface.Surface`, passes it the selected
arrays and the property values, and attaches the result's arrays. The properties of the
operation's number, bool and choice options are generated from its spec (its help is the
tooltip, its bounds the range); structured options (design constraints, a self map's plane or
axis) have hand-written properties parsed into the operation's format.

Every filter takes any dataset (its outer surface is used) and returns its input's own points and
cells with the result arrays added (polygons are triangulated and coincident points merged only
inside; results are mapped back), reports progress (``UpdateProgress``) and raises the
operation's ValueError / TypeError naming the problem. The same classes work in plain VTK
pipelines: ``alg = FVFAKVF(); alg.SetInputDataObject(polydata); alg.Update()``.

Only ``fvfviz.core`` and ``fvfviz.ops`` (numpy + scipy) are used, so ParaView's own Python runs
it. The fvfviz package around (or beside) this file is imported if ``fvfviz`` is not importable.

Debian's ParaView 5.11 on Python 3.11 needs ``inspect.getargspec``: put this folder on
``PYTHONPATH`` so that its ``sitecustomize.py`` restores it (see the docs).

Every output of a filter that solves an eigenbasis says which factorization ran in its field data
``fvf_factorization_backend`` (``cholmod``, ``superlu``, ``dense``, ``cache``); the first time
SuperLU runs in a session the plugin warns (:class:`SlowFactorizationWarning`, in ParaView's
output window) with the fix: ``cholespy`` installed with ``pip install --target DIR`` and DIR on
``PYTHONPATH`` (docs/paraview.rst, "The fast factorization in ParaView's Python").
"""

from __future__ import annotations

import inspect
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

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

from xml.sax.saxutils import escape, quoteattr

import numpy as np
from vtkmodules.numpy_interface import dataset_adapter as dsa
from vtkmodules.util.numpy_support import numpy_to_vtk
from vtkmodules.util.vtkAlgorithm import VTKPythonAlgorithmBase
from vtkmodules.vtkCommonCore import vtkAbstractArray, vtkStringArray
from vtkmodules.vtkCommonDataModel import vtkDataObject, vtkDataSet, vtkPolyData
from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline as _SDDP
from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter

from fvfviz import core as fc
from fvfviz import ops
from fvfviz._vtk import triangulate
from fvfviz.core import dec, trace
from fvfviz.core.cache import SpaceCache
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


class SlowFactorizationWarning(UserWarning):
    """An eigen-solve factorized with SuperLU: ``cholespy`` (CHOLMOD) is not importable in
    ParaView's Python, so eigenbases take several times longer (AKVF on 9.7k vertices: 78 s
    against 9 s)."""


#: Whether this session has warned about SuperLU yet (once per session).
_SLOW_WARNED = [False]
#: The field data where the operations record the factorization (``ops._common.record_sizes``).
FACTORIZATION_FIELD = ops.FACTORIZATION_FIELD

#: The fix :class:`SlowFactorizationWarning` names (docs/paraview.rst).
SLOW_FACTORIZATION_FIX = (
    "pvpython -m pip install --target ~/.local/lib/fvfviz-paraview cholespy, then "
    "export PYTHONPATH=\"$(dirname \"$(fvfviz plugin)\"):$HOME/.local/lib/fvfviz-paraview\" "
    "and restart ParaView (docs/paraview.rst, 'The fast factorization in ParaView's Python')")


def _warn_if_slow(results: list[ops.Result]) -> None:
    """Warn once per session when a result's eigenbasis was factorized with SuperLU."""
    ran = {str(x) for r in results
           for x in np.atleast_1d(r.field_data.get(FACTORIZATION_FIELD, []))}
    if "superlu" in ran and not _SLOW_WARNED[0]:
        import warnings

        _SLOW_WARNED[0] = True
        warnings.warn(f"the eigen-solve factorized with SuperLU because cholespy (CHOLMOD) is not "
                      f"importable in this Python ({sys.executable}); eigenbases take several "
                      f"times longer. To give ParaView the fast path: {SLOW_FACTORIZATION_FIX}.",
                      SlowFactorizationWarning, stacklevel=3)


# -- dataset ⇄ core surface -------------------------------------------------------------------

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

        from fvfviz.core.surface import MeshFixWarning

        warnings.warn(fixed, MeshFixWarning, stacklevel=2)
    out = vtkPolyData()
    out.ShallowCopy(poly)
    return out, surface


def _vectors(out: vtkPolyData, name: str, surface: Surface) -> np.ndarray:
    """The cell vector array ``name`` of the output, per triangle of the core mesh, tangent
    (Surface Streamlines, which has no operation yet)."""
    arr = dsa.WrapDataObject(out).CellData[name]
    if arr is None or isinstance(arr, dsa.VTKNoneArray):
        raise ValueError(f"no cell array named {name!r}: vector fields are cell data.")
    v = np.asarray(arr, dtype=np.float64)
    if v.shape != (surface.n_cells, 3):
        raise ValueError(f"cell array {name!r} must have 3 components, got shape {v.shape}.")
    return dec.tangent_part(surface.tri, surface.face_vectors(v))[0]


def _array_name(alg: VTKPythonAlgorithmBase, idx: int) -> str:
    name = _selected(alg, idx)
    if name is None:
        raise ValueError("select an input array.")
    return name


def _selected(alg: VTKPythonAlgorithmBase, idx: int) -> str | None:
    """The name of the array selected as input array ``idx`` (SetInputArrayToProcess), or None."""
    info = alg.GetInputArrayInformation(idx)
    if info is None or not info.Has(vtkDataObject.FIELD_NAME()):
        return None
    return info.Get(vtkDataObject.FIELD_NAME())


def _data_array(out: vtkPolyData, name: str, *, cells: bool, what: str) -> np.ndarray:
    """The cell (or point) array ``name`` of ``out`` as it is (the operation checks its shape,
    type and values); a ValueError naming ``what`` when it is missing."""
    w = dsa.WrapDataObject(out)
    arr = (w.CellData if cells else w.PointData)[name]
    if arr is None or isinstance(arr, dsa.VTKNoneArray):
        other = (w.PointData if cells else w.CellData)[name]
        elsewhere = other is not None and not isinstance(other, dsa.VTKNoneArray)
        hint = {(True, True): " (it is point data: vector fields are cell data, convert with "
                              "Point Data to Cell Data)",
                (False, True): " (it is cell data: functions are point data)"}.get(
            (cells, elsewhere), "")
        raise ValueError(f"{what}: no {'cell' if cells else 'point'} array named {name!r}{hint}.")
    return np.asarray(arr)


def _point_ids(out: vtkPolyData, name: str, what: str) -> np.ndarray:
    """A point array of ids as int64 (VTK arrays of ids are often float: whole numbers only)."""
    ids = _data_array(out, name, cells=False, what=what)
    if ids.dtype.kind == "f":
        if not np.array_equal(ids, np.round(ids)):
            raise ValueError(f"{what}: {name!r} must hold whole point ids.")
        ids = ids.astype(np.int64)
    return ids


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


def _field_array(name: str, value: Any) -> vtkAbstractArray:
    """A field-data array: strings as a vtkStringArray, numbers as a numeric array."""
    strings = isinstance(value, (list, tuple)) and all(isinstance(x, str) for x in value)
    arr: vtkAbstractArray
    if strings or (isinstance(value, np.ndarray) and value.dtype.kind in "US"):
        arr = texts = vtkStringArray()
        for x in np.atleast_1d(value).tolist():
            texts.InsertNextValue(str(x))
    else:
        arr = numpy_to_vtk(np.ascontiguousarray(np.atleast_1d(value)), deep=True)
    arr.SetName(name)
    return arr


def _new_polydata(geometry: ops.Geometry) -> vtkPolyData:
    """A new vtkPolyData of an operation's point and line set (vertex cells, then lines)."""
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray

    out = vtkPolyData()
    pts = vtkPoints()
    pts.SetData(numpy_to_vtk(np.ascontiguousarray(geometry.points, dtype=np.float64)
                             .reshape(-1, 3), deep=True))
    out.SetPoints(pts)
    verts = np.asarray(geometry.verts, dtype=np.int64)
    cells = vtkCellArray()
    cells.SetData(numpy_to_vtk(np.arange(verts.size + 1, dtype=np.int64), deep=True),
                  numpy_to_vtk(np.ascontiguousarray(verts), deep=True))
    out.SetVerts(cells)
    lines = vtkCellArray()
    lines.SetData(numpy_to_vtk(np.asarray(geometry.line_offsets, dtype=np.int64), deep=True),
                  numpy_to_vtk(np.asarray(geometry.line_points, dtype=np.int64), deep=True))
    out.SetLines(lines)
    return out


def _attach(out: vtkPolyData, result: ops.Result) -> None:
    """The result's point, cell and field arrays added to ``out`` (in its own numbering, as the
    operation gives them), and its active vectors and scalars set."""
    w = dsa.WrapDataObject(out)
    for name, values in result.point_data.items():
        w.PointData.append(np.ascontiguousarray(values), name)
    for name, values in result.cell_data.items():
        w.CellData.append(np.ascontiguousarray(values), name)
    for name, value in result.field_data.items():
        out.GetFieldData().AddArray(_field_array(name, value))
    if result.active_vectors is not None:
        out.GetCellData().SetActiveVectors(result.active_vectors)
    if result.active_scalars is not None:
        out.GetPointData().SetActiveScalars(result.active_scalars)


# -- properties ---------------------------------------------------------------------------------

_ARRAY_XML = """
<StringVectorProperty name="{name}" label="{label}" command="SetInputArrayToProcess"
    number_of_elements="5" element_types="0 0 0 0 2" default_values="{idx}">
  <ArrayListDomain name="array_list" attribute_type="{attribute}" input_domain_name="input_array">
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


def _array_xml(name: str, label: str, idx: int, doc: str, *, vectors: bool) -> str:
    """An input-array selection (a cell vector or a point scalar array of the input)."""
    return _ARRAY_XML.format(name=name, label=label, idx=idx, doc=escape(doc),
                             attribute="Vectors" if vectors else "Scalars")


def _enum_xml(name: str, label: str, command: str, values: list[str], doc: str) -> str:
    entries = "".join(f'<Entry value="{i}" text="{v}"/>' for i, v in enumerate(values))
    return _ENUM_XML.format(name=name, label=label, command=command, entries=entries, doc=doc)


#: Property name and label of the options whose property is older than the specs (scripts and
#: state files use the name), or whose title is no GUI label; others: the title without spaces.
_PROPERTY_NAMES: dict[str, tuple[str | None, str | None]] = {
    "basis": ("Basis", None),
    "tol": ("Tolerance", None),
    "t": ("Time", "Time"),
    "killing": ("KillingWeight", "Killing Weight"),
    "name": ("OutputArrayName", "Output Array Name"),
}
#: Property name and label of each input-array selection (those of the hand-written plugin).
_INPUT_NAMES = {"f": ("SelectFunction", "Function"), "field": ("SelectField", "Vector Field"),
                "a": ("SelectFieldA", "Field A"), "b": ("SelectFieldB", "Field B"),
                "correspondence": ("SelectCorrespondence", "Correspondence")}
#: The basis options, shown after the operation's own (and the output name last).
_SPACE_OPTIONS = ("n_functions", "n_basis_fields", "basis")
_SCALAR_KINDS = ("int", "float", "bool", "str", "floats")


def _property_name(opt: ops.Option) -> tuple[str, str]:
    """``(name, label)`` of an option's property: ``NumberOfFields``, "Number Of Fields"."""
    name, label = _PROPERTY_NAMES.get(opt.name, (None, None))
    label = label or opt.title
    return name or label.replace(" ", ""), label


def _input_name(inp: ops.Input) -> tuple[str, str]:
    title = inp.name.replace("_", " ").title()
    return _INPUT_NAMES.get(inp.name, (f"Select{title.replace(' ', '')}", title))


def _none_is_zero(opt: ops.Option) -> bool:
    """An optional number whose "not given" (None) the property shows as 0, which the option
    does not accept (``singularity_radius``: > 0)."""
    lo = opt.minimum
    return (opt.optional and opt.default is None and opt.kind in ("int", "float")
            and lo is not None and (lo > 0 or (lo == 0 and opt.minimum_exclusive)))


def _option_xml(opt: ops.Option, default: Any) -> str:
    """The ParaView property of a number, bool or string option: IntVectorProperty (an
    EnumerationDomain for choices, a BooleanDomain for a bool), DoubleVectorProperty or
    StringVectorProperty, with the option's bounds as a range domain and its help."""
    name, label = _property_name(opt)
    doc = opt.help + (" 0: the default." if _none_is_zero(opt) else "")
    head = (f"name={quoteattr(name)} label={quoteattr(label)} command={quoteattr('Set' + name)} "
            'number_of_elements="1"')
    tail = f"<Documentation>{escape(doc)}</Documentation>"
    if opt.kind == "bool":
        return (f'<IntVectorProperty {head} default_values="{int(bool(default))}">'
                f'<BooleanDomain name="bool"/>{tail}</IntVectorProperty>')
    if opt.kind == "str" and opt.choices:
        entries = "".join(f"<Entry value=\"{i}\" text={quoteattr(c)}/>"
                          for i, c in enumerate(opt.choices))
        return (f'<IntVectorProperty {head} default_values="{opt.choices.index(default)}">'
                f'<EnumerationDomain name="enum">{entries}</EnumerationDomain>{tail}'
                "</IntVectorProperty>")
    if opt.kind == "str":
        return (f"<StringVectorProperty {head} default_values={quoteattr(default or '')}>{tail}"
                "</StringVectorProperty>")
    kind, domain = (("IntVectorProperty", "IntRangeDomain") if opt.kind == "int" else
                    ("DoubleVectorProperty", "DoubleRangeDomain"))
    bounds = "".join(f' {k}="{v:.17g}"' for k, v in (("min", opt.minimum), ("max", opt.maximum))
                     if v is not None)
    rng = f'<{domain} name="range"{bounds}/>' if bounds else ""
    value = 0 if default is None else default
    return f'<{kind} {head} default_values="{value!r}">{rng}{tail}</{kind}>'


def _from_property(opt: ops.Option, value: Any) -> Any:
    """A property's value as the option's: an enumeration's index as its choice, a boolean's
    0 / 1 as a bool, an empty string (ParaView sends None) as "not given" or "", 0 as "not
    given" for :func:`_none_is_zero`; anything else as it is (the operation checks it)."""
    integer = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if opt.kind == "bool" and integer and value in (0, 1):
        return bool(value)
    if opt.choices and integer and 0 <= value < len(opt.choices):
        return opt.choices[int(value)]
    if opt.kind == "str" and not opt.choices and not value:
        return None if opt.optional else ""
    if _none_is_zero(opt) and value == 0:
        return None
    return value


def _option_setter(opt: ops.Option) -> Callable[..., None]:
    """``Set<Property>(value)``: the option's value for the next run (checked by the
    operation when it runs, so a bad value fails the update instead of keeping the last one)."""
    name, _ = _property_name(opt)

    def setter(self, value):
        self._values[opt.name] = _from_property(opt, value)
        self.Modified()

    setter.__name__ = setter.__qualname__ = f"Set{name}"
    setter.__doc__ = opt.help
    return setter


def _with_spec_properties(cls, op: ops.Operation):
    """Add the properties of an operation's spec to the class: an input-array selection per
    input (in the spec's order: input array 0, 1, ...) and a property per number, bool or
    string option that the class does not handle itself (``HAND_WRITTEN``). ParaView reads
    properties from the class's own ``__dict__`` only, so each setter is named before it is
    decorated and injected (not inherited)."""
    spec = op.spec
    cls.OP = spec.name
    front, back = [], []
    cls.GENERATED = generated = {}  # method -> its property's XML (read by the tests)
    for k, inp in enumerate(spec.inputs):
        name, label = _input_name(inp)

        def select(self, *args):
            pass

        select.__name__ = select.__qualname__ = f"Set{name}Array"
        xml = _array_xml(name, label, k, inp.help, vectors=inp.kind == "cell_vectors")
        setattr(cls, select.__name__, smproperty.xml(xml)(select))
        front.append(select.__name__)
        generated[select.__name__] = xml
    shown = [o for o in spec.options if o.kind in _SCALAR_KINDS and o.name not in cls.HAND_WRITTEN]
    shown.sort(key=lambda o: 2 if o.name == "name" else o.name in _SPACE_OPTIONS)  # stable
    for opt in shown:
        default = cls.PROPERTY_DEFAULTS.get(opt.name, opt.default)
        if default is None and not (opt.optional or _none_is_zero(opt)):
            raise TypeError(f"{cls.__name__}: the option {opt.name} has no default; give its "
                            "property's in PROPERTY_DEFAULTS.")
        command, xml = f"Set{_property_name(opt)[0]}", _option_xml(opt, default)
        setattr(cls, command, smproperty.xml(xml)(_option_setter(opt)))
        back.append(command)
        generated[command] = xml
    cls._property_order = (front, back)
    return cls


def _original(obj):
    """The object under ParaView's decorator wrappers (they wrap classes too)."""
    while hasattr(obj, "_pv_original_func"):
        obj = obj._pv_original_func
    return obj


def _in_definition_order(cls, summary: str | None = None):
    """Show the properties in a fixed order: the input arrays, the filter's hand-written
    properties, the operation's options, then the basis sizes and the output name. ParaView
    sorts the properties of methods by name, but keeps those of the class in order, so each
    method's property moves to the class. The operation's summary and the class docstring
    become the filter's documentation."""
    klass = _original(cls)
    xmls = list(klass.__dict__.get("_pvsm_property_xmls", []))
    doc = " ".join(f"{summary or ''} {klass.__doc__ or ''}".split())
    if doc:  # the filter's description (ParaView's help and the menu's tooltip)
        short = doc.split(". ")[0].rstrip(".") + "."
        xmls.insert(0, f"<Documentation short_help={quoteattr(short)} "
                       f"long_help={quoteattr(short)}>{escape(doc)}</Documentation>")
    front, back = klass.__dict__.get("_property_order", ([], []))
    items = list(klass.__dict__.items())
    rank = {**{n: 0 for n in front}, **{n: 2 for n in back}}
    items.sort(key=lambda kv: rank.get(kv[0], 1))  # stable: definition order within each
    for _, value in items:
        for f in {id(value): value, id(_original(value)): _original(value)}.values():
            if not isinstance(f, type) and "_pvsm_property_xmls" in getattr(f, "__dict__", {}):
                if f is _original(value):
                    xmls += f.__dict__["_pvsm_property_xmls"]
                del f.__dict__["_pvsm_property_xmls"]
    klass._pvsm_property_xmls = xmls
    return cls


def _fvf_filter(name: str, label: str, *, op: str | None = None,
                data_types: tuple[str, ...] = ("vtkDataSet",), keep_input_visible: bool = False,
                second_input: str | None = None):
    """The decorators every FVF filter shares: proxy, menu, a dataset input (and a second one
    named ``second_input``), and with ``op`` the properties of that operation's spec."""

    def deco(cls):
        summary = None
        if op is not None:
            operation = ops.get(op)
            cls = _with_spec_properties(cls, operation)
            summary = operation.spec.summary
        if second_input is not None:
            cls = smdomain.datatype(dataTypes=list(data_types),
                                    composite_data_supported=False)(cls)
            cls = smproperty.input(name=second_input, port_index=1)(cls)
        cls = smdomain.datatype(dataTypes=list(data_types), composite_data_supported=False)(cls)
        cls = smproperty.input(name="Input", port_index=0)(cls)
        cls = _in_definition_order(cls, summary)
        cls = smhint.xml('<ShowInMenu category="FVF"/>')(cls)
        if keep_input_visible:  # lines drawn on the surface: Apply must not hide the surface
            cls = smhint.xml('<Visibility replace_input="0"/>')(cls)
        return smproxy.filter(name=name, label=label)(cls)

    return deco


# -- the filters ----------------------------------------------------------------------------------

class _FVFBase(VTKPythonAlgorithmBase):
    """Shared plumbing: any dataset in (its surface is used), vtkPolyData out."""

    def __init__(self, n_inputs: int = 1, n_outputs: int = 1) -> None:
        super().__init__(nInputPorts=n_inputs, nOutputPorts=n_outputs, outputType="vtkPolyData")

    def FillInputPortInformation(self, port, info):
        info.Set(self.INPUT_REQUIRED_DATA_TYPE(), "vtkDataSet")
        return 1


class _OpFilter(_FVFBase):
    """A filter that runs the operation ``OP`` of :mod:`fvfviz.ops` on its inputs' surfaces:
    the input arrays selected (input array k is the spec's k-th input; an optional field
    defaults to the active cell vectors), the generated properties' values and, from
    :meth:`_options` of a subclass, those of its hand-written properties. Each result goes to
    an output port (a list of results: result k to port k) on the points and cells of the
    input it belongs to."""

    OP: ClassVar[str] = ""
    #: The properties generated from the spec: setter name -> XML, in the order shown.
    GENERATED: ClassVar[dict[str, str]] = {}
    #: Options the class sets from hand-written properties (no generated property).
    HAND_WRITTEN: ClassVar[frozenset[str]] = frozenset()
    #: Property defaults of options whose spec has none (a required option).
    PROPERTY_DEFAULTS: ClassVar[dict[str, Any]] = {}

    def __init__(self, n_inputs: int = 1, n_outputs: int = 1) -> None:
        super().__init__(n_inputs, n_outputs)
        self._values: dict[str, Any] = dict(self.PROPERTY_DEFAULTS)

    def _options(self, outs: list[vtkPolyData], outInfo) -> dict[str, Any]:
        """The operation's options: the generated properties' values (subclasses add those of
        their hand-written properties)."""
        return dict(self._values)

    def _inputs(self, outs: list[vtkPolyData]) -> dict[str, np.ndarray]:
        """The operation's input arrays, from the arrays selected as input arrays 0, 1, ..."""
        arrays = {}
        for k, inp in enumerate(ops.get(self.OP).spec.inputs):
            out, (_, what) = outs[inp.surface], _input_name(inp)
            name = _selected(self, k)
            if name is None and inp.kind == "cell_vectors" and not inp.required:
                vectors = out.GetCellData().GetVectors()
                name = vectors.GetName() if vectors is not None else None
            if name is None:
                raise ValueError(f"{what}: select an input array"
                                 + (" (the input has no active cell vectors)."
                                    if inp.kind == "cell_vectors" and not inp.required else "."))
            arrays[inp.name] = (_point_ids(out, name, what) if inp.kind == "point_ids" else
                                _data_array(out, name, cells=inp.kind == "cell_vectors",
                                            what=what))
        return arrays

    def _progress(self) -> dict[str, Callable[[int, int], None]]:
        """Callbacks reporting the eigen-solve, the basis and the operator tensor through
        ``UpdateProgress`` (0.05-0.45, 0.45-0.6, 0.6-0.9); never back (several solves)."""
        last = [0.05]

        def report(lo: float, width: float) -> Callable[[int, int], None]:
            def update(done: int, total: int) -> None:
                x = lo + width * done / max(total, 1)
                if x > last[0]:
                    last[0] = x
                    self.UpdateProgress(x)
            return update

        return {"eigen_progress": report(0.05, 0.4), "basis_progress": report(0.45, 0.15),
                "chunk_progress": report(0.6, 0.3)}

    def _finish(self, out: vtkPolyData, outInfo) -> None:
        """Subclasses: ParaView-specific additions to an output."""

    def RequestData(self, request, inInfo, outInfo):
        op = ops.get(self.OP)
        pairs = [_surface(vtkDataObject.GetData(inInfo[k]))
                 for k in range(self.GetNumberOfInputPorts())]
        outs, surfaces = [p[0] for p in pairs], [p[1] for p in pairs]
        options = self._options(outs, outInfo)
        op.spec.check_options(options)  # before the input arrays, as the filters do
        self.UpdateProgress(0.05)
        context = ops.Context(cache=_CACHE, progress=self._progress())
        result = op(surfaces, self._inputs(outs), options, context)
        results = result if isinstance(result, list) else [result]
        _warn_if_slow(results)
        for port, res in enumerate(results):
            # a new point and line set (topology), else the arrays on the input's surface
            out = outs[res.surface] if res.geometry is None else _new_polydata(res.geometry)
            _attach(out, res)
            self._finish(out, outInfo)
            vtkPolyData.GetData(outInfo, port).ShallowCopy(out)
        self.UpdateProgress(1.0)
        return 1


@_fvf_filter("FVFAKVF", "FVF AKVF", op="akvf")
class FVFAKVF(_OpFilter):
    """Cell arrays akvf_0 ..., residuals in field data."""


@_fvf_filter("FVFFlow", "FVF Flow", op="flow")
class FVFFlow(_OpFilter):
    """With Use Animation Time, t is the animation's time (from 0 to End Time); the time used
    is in the field data fvf_flow_time."""

    PROPERTY_DEFAULTS: ClassVar[dict[str, Any]] = {"t": 1.0}

    def __init__(self) -> None:
        super().__init__()
        self._animate, self._t_end = 0, 5.0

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

    def _time(self, outInfo) -> Any:
        """Time, or the time asked of the pipeline with Use Animation Time."""
        info = outInfo.GetInformationObject(0)
        if self._animate and info.Has(_SDDP.UPDATE_TIME_STEP()):
            return float(info.Get(_SDDP.UPDATE_TIME_STEP()))
        return self._values.get("t")

    def _options(self, outs, outInfo):
        return {**self._values, "t": self._time(outInfo)}

    def _finish(self, out, outInfo):
        t = np.asarray(self._time(outInfo), dtype=float).ravel()  # one time or several
        out.GetFieldData().AddArray(_field_array("fvf_flow_time", t))

    def RequestData(self, request, inInfo, outInfo):
        done = super().RequestData(request, inInfo, outInfo)
        if self._animate:  # the shallow copy does not carry the data's own information
            vtkPolyData.GetData(outInfo).GetInformation().Set(vtkDataObject.DATA_TIME_STEP(),
                                                              self._time(outInfo))
        return done


@_fvf_filter("FVFLieBracket", "FVF Lie Bracket", op="lie_bracket")
class FVFLieBracket(_OpFilter):
    """Cell array lie_bracket."""


@_fvf_filter("FVFCovariantDerivative", "FVF Covariant Derivative", op="covariant_derivative")
class FVFCovariantDerivative(_OpFilter):
    """Cell array covariant_derivative."""


@_fvf_filter("FVFSymmetrize", "FVF Symmetrize", op="symmetrize")
class FVFSymmetrize(_OpFilter):
    """Point array symmetrized."""


def _ids(text: str | None, what: str) -> list[int]:
    if text is None:  # ParaView passes an empty string property as None
        return []
    try:
        return [int(c) for c in str(text).replace(",", " ").split()]
    except ValueError:
        raise ValueError(f"{what}: give whole numbers separated by spaces, got {text!r}.") from None


def _numbers(text: str | None, what: str) -> list[float]:
    try:
        return [float(x) for x in str(text or "").replace(",", " ").split()]
    except ValueError:
        raise ValueError(f"{what}: give numbers, got {text!r}.") from None


def _directions(cells: list[int], numbers: list[float]) -> list[tuple[int, list[float]]]:
    """The ``directions`` option (cell id, vector) from the Constraint Cells and Constraint
    Directions properties (one x y z per cell)."""
    if len(numbers) != 3 * len(cells):
        raise ValueError(f"give one x y z direction per constraint cell: {len(cells)} cells, "
                         f"{len(numbers)} numbers.")
    return [(c, numbers[3 * k:3 * k + 3]) for k, c in enumerate(cells)]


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


@_fvf_filter("FVFDesign", "FVF Design", op="design")
class FVFDesign(_OpFilter):
    """Directions at cells, zeros and singularities at points (ids of the input), and a
    symmetry or anti-symmetry under the reflection in the plane with normal Symmetry Direction
    or the rotation about that axis by Symmetry Angle (degrees; both through the centroid)."""

    HAND_WRITTEN: ClassVar[frozenset[str]] = frozenset(
        {"directions", "zeros", "singularities", "symmetries", "antisymmetries"})

    def __init__(self) -> None:
        super().__init__()
        self._cells: list[int] = [0]
        self._dirs: list[float] = [1.0, 0.0, 0.0]
        self._zeros: list[int] = []
        self._sing_points: list[int] = []
        self._sing_kinds: list[str] = []
        self._sym = "none"
        self._sym_vec, self._sym_angle, self._sym_weight = [1.0, 0.0, 0.0], 180.0, 1.0

    @smproperty.xml(_CELLS_XML)
    def SetConstraintCells(self, text):
        self._cells = _ids(text, "Constraint Cells")
        self.Modified()

    @smproperty.xml(_DIRECTIONS_XML)
    def SetConstraintDirections(self, text):
        self._dirs = _numbers(text, "Constraint Directions")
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
        self._sym_weight = float(w)
        self.Modified()

    def _options(self, outs, outInfo):
        if len(self._sing_kinds) != len(self._sing_points):
            raise ValueError(f"give one Singularity Kind per Singularity Point: "
                             f"{len(self._sing_points)} points, {len(self._sing_kinds)} kinds.")
        o = {**self._values, "directions": _directions(self._cells, self._dirs),
             "zeros": list(self._zeros),
             "singularities": list(zip(self._sing_points, self._sing_kinds, strict=True))}
        if self._sym != "none":
            kind, how = self._sym.split()
            symmetry = ({"reflection": self._sym_vec} if how == "reflection" else
                        {"rotation": self._sym_vec, "angle": math.radians(self._sym_angle)})
            o["symmetries" if kind == "sym" else "antisymmetries"] = [(symmetry, self._sym_weight)]
        return o


@_fvf_filter("FVFSelfMap", "FVF Self Map", op="self_map")
class FVFSelfMap(_OpFilter):
    """Point array self_map: the point each point's image lands on; the mirror plane (normal
    Direction) or the rotation axis (Direction, by Angle in degrees) passes through the
    centroid."""

    HAND_WRITTEN: ClassVar[frozenset[str]] = frozenset({"angle"})  # in degrees here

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

    def _options(self, outs, outInfo):
        key = "reflection_normal" if self._kind == "reflection" else "rotation_axis"
        return {**self._values, key: self._vec, "angle": math.radians(self._angle)}


@_fvf_filter("FVFTransport", "FVF Transport", op="transport", second_input="Target")
class FVFTransport(_OpFilter):
    """The output is the Target with the cell array transported; the map's quality in its field
    data."""

    def __init__(self) -> None:
        super().__init__(n_inputs=2)


@_fvf_filter("FVFJointDesign", "FVF Joint Design", op="joint_design", second_input="Target")
class FVFJointDesign(_OpFilter):
    """Directions prescribed at cells of the input, a Killing term on both, and a coupling that
    makes the two fields correspond through a point-to-point map (their operators commute with
    its functional map), so the Target's field follows the input's constraints. Output port 0:
    the input with cell array design; port 1: the Target with design."""

    def __init__(self) -> None:
        super().__init__(n_inputs=2, n_outputs=2)
        self._cells: list[int] = [0]
        self._dirs: list[float] = [1.0, 0.0, 0.0]
        self._killing, self._coupling = 1.0, 1.0

    @smproperty.xml(_array_xml("SelectCorrespondence", "Correspondence", 0,
                               "Point array of the input: for each point, the id of the Target "
                               "point it maps to.", vectors=False))
    def SetCorrespondenceArray(self, *args):
        pass

    @smproperty.xml(_CELLS_XML)
    def SetConstraintCells(self, text):
        self._cells = _ids(text, "Constraint Cells")
        self.Modified()

    @smproperty.xml(_DIRECTIONS_XML)
    def SetConstraintDirections(self, text):
        self._dirs = _numbers(text, "Constraint Directions")
        self.Modified()

    @smproperty.xml("""
<DoubleVectorProperty name="KillingWeight" label="Killing Weight" command="SetKillingWeight"
    number_of_elements="1" default_values="1.0">
  <DoubleRangeDomain name="range" min="0"/>
  <Documentation>Weight of the term that makes each field nearly Killing (0: none).
  </Documentation>
</DoubleVectorProperty>""")
    def SetKillingWeight(self, w):
        self._killing = w
        self.Modified()

    @smproperty.xml("""
<DoubleVectorProperty name="CouplingWeight" label="Coupling Weight" command="SetCouplingWeight"
    number_of_elements="1" default_values="1.0">
  <DoubleRangeDomain name="range" min="0"/>
  <Documentation>Weight of the term that makes the Target's field the image of the input's
  through the correspondence (0: two independent designs).</Documentation>
</DoubleVectorProperty>""")
    def SetCouplingWeight(self, w):
        self._coupling = w
        self.Modified()

    def _options(self, outs, outInfo):
        name = _selected(self, 0)
        if name is None:
            raise ValueError("Correspondence: select an input array.")
        corr = _point_ids(outs[0], name, "Correspondence")
        return {**self._values,
                "constraints": [{"directions": _directions(self._cells, self._dirs),
                                 "killing": self._killing}, {"killing": self._killing}],
                "couplings": [(0, 1, corr, self._coupling)]}


@_fvf_filter("FVFGradient", "FVF Gradient", op="gradient")
class FVFGradient(_OpFilter):
    """Cell array gradient (or rotated_gradient: along the level sets)."""


@_fvf_filter("FVFSingularities", "FVF Singularities", op="singularities")
class FVFSingularities(_OpFilter):
    """Point array singularity_index; on a closed surface the indices sum to the Euler
    characteristic (field data singularity_index_total)."""


@_fvf_filter("FVFHodge", "FVF Hodge Decomposition", op="hodge")
class FVFHodge(_OpFilter):
    """The Helmholtz-Hodge decomposition of a cell vector field: cell arrays hodge_gradient,
    hodge_cogradient and hodge_harmonic (L2-orthogonal), point arrays hodge_u and hodge_v."""


@_fvf_filter("FVFTopology", "FVF Topology", op="topology", keep_input_visible=True)
class FVFTopology(_OpFilter):
    """A new output: the critical points as vertices (point arrays kind, index, eigenvalues,
    eigenvalues_imag) and the separatrices as lines (cell arrays saddle, direction, end_kind,
    end_point, length); the code names in the field data kind_names."""


@_fvf_filter("FVFRepair", "FVF Repair")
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




@_fvf_filter("FVFStreamlines", "FVF Surface Streamlines", keep_input_visible=True,
             second_input="Seeds")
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

    @smproperty.xml(_array_xml("SelectField", "Vector Field", 0, "Cell vector field to trace.",
                               vectors=True))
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
