"""PyVista filters: ``mesh.fvf_akvf()``, ``mesh.fvf_flow(f, t)``, ...

Every filter is a typed function here (``fvfviz.akvf(mesh, ...)``) and a PyVista accessor of the
same name with an ``fvf_`` prefix (``mesh.fvf_akvf(...)``), registered through the
``pyvista.accessors`` entry points, so ``import pyvista`` finds them without importing fvfviz
first. Each is a thin adapter over the operation of the same name in :mod:`fvfviz.ops` (which
owns the checks, defaults, method choices, warnings and output names, for every front end): the
PolyData is made into a :class:`~fvfviz.core.surface.Surface`, named arrays are looked up, the
operation runs and its arrays are attached to a copy of the input.

Conventions (the public contract)
---------------------------------
- The input mesh is never modified; a new mesh is returned unless ``inplace=True``.
- Vector fields are **cell data**, shape ``(n_cells, 3)``, world coordinates, tangent to the
  cells; scalar functions are **point data**. Inputs are array names or numpy arrays.
- Each returned mesh has its new vector field set as the active vectors.
- Non-tangent input fields are projected onto the faces with a
  :class:`~fvfviz.core.NonTangentFieldWarning`.
- Spectral sizes: ``n_functions`` (N_f) Laplace–Beltrami eigenfunctions and ``n_basis_fields``
  (N_D) basis fields, lowered to what the mesh supports (with a
  :class:`~fvfviz.ops.BasisSizeWarning`); the sizes used are stored in the field data
  ``fvf_n_functions`` and ``fvf_n_basis_fields``.
- Bases are cached (:data:`default_cache`, keyed by geometry and sizes):
  a second call on the same mesh reuses them. Pass ``cache=None`` to recompute, or a directory
  (``cache="~/.cache/fvfviz"``) to keep the Laplace–Beltrami bases on disk across sessions.
- ``progress_bar=True`` (filters that build bases) reports the long steps on stderr.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
import pyvista as pv
from numpy.typing import ArrayLike, NDArray

from . import _accessors, _bridge, ops
from ._bridge import MeshFixWarning
from ._progress import Progress
from ._vtk import triangulate
from .core.cache import SpaceCache
from .core.surface import Surface as CoreMesh
from .ops import AKVFQualityWarning, FlowAccuracyWarning, TransportQualityWarning

__all__ = [
    "AKVFQualityWarning",
    "CoreMesh",
    "FlowAccuracyWarning",
    "MeshFixWarning",
    "TransportQualityWarning",
    "akvf",
    "core_mesh",
    "covariant_derivative",
    "design",
    "flow",
    "gradient",
    "hodge",
    "joint_design",
    "lie_bracket",
    "repair",
    "self_map",
    "singularities",
    "symmetrize",
    "topology",
    "transport",
]

#: ``progress_bar=`` of the filters: bars on stderr (True), nothing (False) or a callable
#: receiving each progress line.
ProgressBar: TypeAlias = "bool | Callable[[str], None]"


class _DefaultCache:
    """The ``cache=`` default: :data:`default_cache` (a named sentinel, so signatures read
    ``cache=default_cache`` in help and the docs)."""

    def __repr__(self) -> str:
        return "default_cache"


_DEFAULT: Any = _DefaultCache()

# --------------------------------------------------------------------------------------------
# the adapter: PolyData ⇄ core Surface, around fvfviz.ops


#: The cache the filters share by default: in memory, for this process (the filter layer owns
#: it; fvfviz.core holds no global state).
default_cache = SpaceCache()
#: One cache per directory given as ``cache=`` (the bases in memory too, for the session).
_DIRECTORY_CACHES: dict[Path, SpaceCache] = {}


def _cache(cache: Any) -> SpaceCache:
    """``cache=`` of the filters: the default (in memory), None (no caching), a SpaceCache, or a
    directory (str or path) where the Laplace–Beltrami bases are kept across sessions."""
    if cache is _DEFAULT:
        return default_cache
    if cache is None:
        return SpaceCache(maxsize=0)
    if isinstance(cache, (str, os.PathLike)):
        where = Path(cache).expanduser().resolve()
        if where not in _DIRECTORY_CACHES:
            _DIRECTORY_CACHES[where] = SpaceCache(directory=where)
        return _DIRECTORY_CACHES[where]
    if not isinstance(cache, SpaceCache):
        raise TypeError(f"cache must be a fvfviz.core.cache.SpaceCache, a directory or None, "
                        f"got {type(cache).__name__}.")
    return cache


def _input_array(poly: pv.PolyData, inp: ops.Input, value: Any) -> Any:
    """A named or given input array of ``poly`` (None stays None for an optional field with no
    active vectors is an error of :func:`_bridge.cell_vectors`)."""
    if inp.kind == "cell_vectors":
        return _bridge.cell_vectors(poly, value, name=inp.name)
    if inp.kind == "point_scalars":
        return _bridge.point_array(poly, value, name=inp.name)
    return value  # point ids: checked by Surface.vertex_map


def _attach(out: pv.PolyData, result: ops.Result) -> pv.PolyData:
    for k, v in result.point_data.items():
        out.point_data[k] = v
    for k, v in result.cell_data.items():
        out.cell_data[k] = v
    for k, v in result.field_data.items():
        out.field_data[k] = v
    if result.active_vectors is not None:
        out.set_active_vectors(result.active_vectors, preference="cell")
    if result.active_scalars is not None:
        out.set_active_scalars(result.active_scalars, preference="point")
    return out


def _new_polydata(geometry: ops.Geometry) -> pv.PolyData:
    """A new PolyData of an operation's point and line set (vertex cells, then lines)."""
    verts = np.asarray(geometry.verts, dtype=np.int64)
    offsets = np.asarray(geometry.line_offsets, dtype=np.int64)
    ids = np.asarray(geometry.line_points, dtype=np.int64)
    out = pv.PolyData(np.asarray(geometry.points, dtype=np.float64).reshape(-1, 3))
    if verts.size:
        out.verts = np.column_stack([np.ones_like(verts), verts]).ravel()
    if offsets.size > 1:
        counts = np.diff(offsets)
        out.lines = np.insert(ids, offsets[:-1], counts)
    return out


def _apply(name: str, mesh: pv.PolyData | Sequence[pv.PolyData], inputs: Mapping[str, Any],
           arguments: Mapping[str, Any], *, inplace: bool = False, cache: Any = _DEFAULT,
           progress_bar: ProgressBar = False) -> Any:
    """Run the operation ``name`` on PolyData: the filter's own ``arguments`` (its ``locals()``)
    give the operation's options; the result is a copy of the (first, or each) mesh with the
    arrays attached, or the mesh itself with ``inplace``; a new PolyData for an operation that
    makes its own geometry (:class:`~fvfviz.ops.Geometry`)."""
    op = ops.get(name)
    options = {o.name: arguments[o.name] for o in op.spec.options if o.name in arguments}
    op.spec.check_options(options)  # cheap checks before any mesh work
    if not isinstance(inplace, bool):
        raise TypeError(f"inplace must be a bool, got {type(inplace).__name__}.")
    context = ops.Context(cache=_cache(cache), progress=Progress.of(progress_bar).callbacks())
    polys = [_bridge.as_polydata(m) for m in mesh] if isinstance(mesh, (list, tuple)) else [
        _bridge.as_polydata(mesh)]
    arrays = {i.name: _input_array(polys[i.surface], i, inputs.get(i.name))
              for i in op.spec.inputs if inputs.get(i.name) is not None
              or (i.kind == "cell_vectors" and not i.required)}
    surfaces = [_bridge.bridge(p) for p in polys]
    result = op(surfaces, arrays, options, context)
    if isinstance(result, list):  # one result per mesh
        return [_attach(polys[r.surface].copy(deep=True), r) for r in result]
    if result.geometry is not None:  # a new point and line set
        return _attach(_new_polydata(result.geometry), result)
    base = polys[result.surface]
    return _attach(base if inplace and result.surface == 0 else base.copy(deep=True), result)


# --------------------------------------------------------------------------------------------
# filters


def akvf(mesh: pv.PolyData, n_fields: int = 1, *, n_functions: int = 100,
         n_basis_fields: int = 100, basis: str = "gradient", method: str = "fvf",
         inplace: bool = False, cache: Any = _DEFAULT, progress_bar: ProgressBar = False
         ) -> pv.PolyData:
    """Approximately Killing vector fields (paper Section 5.2).

    The fields whose operators commute best with the Laplace–Beltrami operator,
    ``min ‖D_V Λ - Λ D_V‖`` over unit-L2 fields, ordered by that residual.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface (polygons are triangulated, seam duplicates merged).
    n_fields : int, default: 1
        How many fields.
    n_functions, n_basis_fields : int, default: 100
        N_f and N_D.
    basis : {"gradient", "hodge"}
        Vector-field basis (see :func:`fvfviz.core.vector_field_basis`).
    method : {"fvf", "killing_energy"}
        ``"fvf"``: this paper. ``"killing_energy"``: the Ben-Chen et al. 2010 baseline (smallest
        eigen-1-forms of the Killing energy; ``n_functions``/``n_basis_fields`` are unused).
    inplace : bool, default: False
    cache : SpaceCache, directory or None
        Where bases are kept (default: in memory, shared); a directory keeps them on disk.
    progress_bar : bool or callable, default: False
        Report the long steps (eigen-solves, operator tensor): True for bars on stderr, or a
        callable receiving each progress line.

    Returns
    -------
    pyvista.PolyData
        Cell arrays ``akvf_0 … akvf_{n_fields-1}`` (unit L2 norm over the surface), field data
        ``akvf_residuals`` (relative commutator residual, ascending, or Killing energy for the
        baseline); for ``method="fvf"`` also ``akvf_component`` (the connected piece holding most
        of each field's energy) and ``akvf_component_area`` (that piece's share of the area);
        active vectors ``akvf_0``. An :class:`AKVFQualityWarning` says when the best field is
        far from Killing, or lives on a piece with less than 5% of the area.

    Examples
    --------
    >>> import pyvista as pv
    >>> import fvfviz
    >>> out = pv.Sphere(theta_resolution=24, phi_resolution=24).fvf_akvf(3)
    >>> [name for name in out.cell_data if name.startswith("akvf")]
    ['akvf_0', 'akvf_1', 'akvf_2']
    >>> bool(out.field_data["akvf_residuals"].max() < 0.05)
    True
    """
    return _apply("akvf", mesh, {}, locals(), inplace=inplace, cache=cache,
                  progress_bar=progress_bar)


def flow(mesh: pv.PolyData, f: ArrayLike | str, t: float | Sequence[float], *,
         field: ArrayLike | str | None = None, method: str = "auto", n_functions: int = 100,
         name: str = "fvf_flow", inplace: bool = False, cache: Any = _DEFAULT) -> pv.PolyData:
    """Flow a function along a vector field: ``f ∘ Φ^t`` (Lemma 2.5).

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    f : str or array_like, shape (n_points,)
        Point scalar (name or values).
    t : float or sequence of float
        Flow time(s), in the field's own units: a point moves along its flow line at the field's
        speed, so a field of speed ``s`` moves it by ``s·t`` (the AKVFs have unit L2 norm over
        the surface, so their speed grows as the mesh gets smaller: scale ``t`` by the mesh,
        e.g. ``t = 0.25 * mesh.length / speed.max()`` for a quarter diagonal). Negative times
        flow backwards. A time that would carry the fastest points more than 10 times across
        the mesh warns before it starts (:class:`~fvfviz.ops.FlowCostWarning`).
    field : str or array_like, shape (n_cells, 3), optional
        Cell vectors (name or values); default: the active cell vectors.
    method : {"auto", "trace", "spectral", "hat"}
        ``"trace"``: characteristics — every point follows its exact flow line of the per-face
        field and takes the interpolated value of ``f`` there; stable for any field and time
        (values stay in ``[min f, max f]``), accurate to ~0.3% on a 2.5k-vertex sphere at
        ``t = 3`` for the flow of ``∇z``; its cost grows with the distance travelled.
        ``"spectral"``: ``exp(t D_V) f`` with the dense ``N_f × N_f`` operator (Eq. 12; f is first
        projected on the eigenbasis): exact for Killing fields resolved by the basis and
        independent of ``t``, but for other fields the flowed function leaves the eigenbasis'
        span. ``"auto"`` (default): ``"spectral"`` when the field is approximately Killing (its
        operator's relative commutator with the Laplacian at most ``AKVF_RESIDUAL_WARN``) and the
        result stays within 1% of the range of ``f``, else ``"trace"``. ``"hat"``:
        ``expm_multiply`` of the sparse hat-basis operator; unstable on real meshes (eigenvalues
        with large positive real parts at tiny vertex areas). ``"spectral"`` and ``"hat"`` warn
        (:class:`FlowAccuracyWarning`) when the result leaves the initial range by more than 5%
        of its width. The method used is stored in the field data ``name + "_method"``.
    n_functions : int, default: 100
        N_f for ``method="spectral"``.
    name : str, default: "fvf_flow"
        For a scalar ``t`` one point array ``name``; for a sequence, ``name_0, name_1, …`` plus the
        field data ``name_times``.
    inplace : bool, default: False
        Add the arrays to ``mesh`` itself instead of a copy.
    cache : SpaceCache, directory or None
        Where bases are kept (default: in memory, shared); a directory keeps them on disk.

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    >>> c = s.cell_centers().points
    >>> s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], c)
    >>> out = s.fvf_flow(s.points[:, 0], np.pi / 2, field="rot")
    >>> err = np.abs(out.point_data["fvf_flow"] + s.points[:, 1]).max()
    >>> bool(err < 0.05)
    True
    """
    return _apply("flow", mesh, {"f": f, "field": field}, locals(), inplace=inplace,
                  cache=cache)


def lie_bracket(mesh: pv.PolyData, a: ArrayLike | str, b: ArrayLike | str, *,
                n_functions: int = 100, n_basis_fields: int = 100, basis: str = "gradient",
                name: str = "lie_bracket", inplace: bool = False, cache: Any = _DEFAULT,
                progress_bar: ProgressBar = False) -> pv.PolyData:
    """The Lie bracket ``[V_a, V_b]`` from ``D_a D_b - D_b D_a`` (paper Eq. 5).

    Both fields are first projected on the N_D basis fields.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface (polygons are triangulated, seam duplicates merged).
    a, b : str or array_like, shape (n_cells, 3)
        The fields ``V_a`` and ``V_b`` (cell array names or values).
    n_functions, n_basis_fields : int, default: 100
        N_f and N_D.
    basis : {"gradient", "hodge"}
        Vector-field basis (see :func:`fvfviz.core.vector_field_basis`).
    name : str, default: "lie_bracket"
        Name of the output cell array.
    inplace : bool, default: False
        Add the arrays to ``mesh`` itself instead of a copy.
    cache : SpaceCache, directory or None
        Where bases are kept (default: in memory, shared); a directory keeps them on disk.
    progress_bar : bool or callable, default: False
        Report the long steps: True for bars on stderr, or a callable receiving each progress
        line.

    Returns
    -------
    pyvista.PolyData
        Cell array ``name`` (default ``"lie_bracket"``, active vectors) and field data
        ``name + "_residual"`` (how far the commutator is from a vector field's operator).

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    >>> c = s.cell_centers().points
    >>> s.cell_data["x"] = np.cross([1.0, 0, 0], c)
    >>> s.cell_data["y"] = np.cross([0, 1.0, 0], c)
    >>> out = s.fvf_lie_bracket("x", "y")
    >>> z = np.cross([0, 0, 1.0], c)  # [X_x, X_y] = -X_z
    >>> cosine = np.sum(out.cell_data["lie_bracket"] * z) / np.sum(z * z)
    >>> bool(cosine < -0.9)
    True
    """
    return _apply("lie_bracket", mesh, {"a": a, "b": b}, locals(), inplace=inplace,
                  cache=cache, progress_bar=progress_bar)


def covariant_derivative(mesh: pv.PolyData, a: ArrayLike | str, b: ArrayLike | str, *,
                         n_functions: int = 100, n_basis_fields: int = 100,
                         basis: str = "gradient", name: str = "covariant_derivative",
                         inplace: bool = False, cache: Any = _DEFAULT,
                         progress_bar: ProgressBar = False) -> pv.PolyData:
    """The covariant derivative ``∇_{V_a} V_b`` through the Koszul formula (paper Eq. 7).

    See :func:`fvfviz.core.algebra.covariant_derivative` for the discretization.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface (polygons are triangulated, seam duplicates merged).
    a, b : str or array_like, shape (n_cells, 3)
        The fields ``V_a`` and ``V_b`` (cell array names or values).
    n_functions, n_basis_fields : int, default: 100
        N_f and N_D.
    basis : {"gradient", "hodge"}
        Vector-field basis (see :func:`fvfviz.core.vector_field_basis`).
    name : str, default: "covariant_derivative"
        Name of the output cell array.
    inplace : bool, default: False
        Add the array to ``mesh`` itself instead of a copy.
    cache : SpaceCache, directory or None
        Where bases are kept (default: in memory, shared); a directory keeps them on disk.
    progress_bar : bool or callable, default: False
        Report the long steps: True for bars on stderr, or a callable receiving each progress
        line.

    Returns
    -------
    pyvista.PolyData
        Cell array ``name`` (default ``"covariant_derivative"``, active vectors).

    Examples
    --------
    On the unit sphere ``∇_X X`` of the rotation X = e_z × p points towards the axis.

    >>> import numpy as np, pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    >>> c = s.cell_centers().points
    >>> s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], c)
    >>> out = s.fvf_covariant_derivative("rot", "rot")
    >>> radial = -c[:, :2] / np.linalg.norm(c[:, :2], axis=1, keepdims=True)
    >>> v = out["covariant_derivative"][:, :2]
    >>> bool(np.mean(np.sum(v * radial, axis=1) > 0) > 0.9)
    True
    """
    return _apply("covariant_derivative", mesh, {"a": a, "b": b}, locals(),
                  inplace=inplace, cache=cache, progress_bar=progress_bar)


def transport(mesh: pv.PolyData, target: pv.PolyData, field: ArrayLike | str | None = None, *,
              correspondence: ArrayLike, method: str = "pushforward", n_functions: int = 200,
              n_basis_fields: int = 100, basis: str = "gradient", name: str = "transported",
              cache: Any = _DEFAULT, progress_bar: ProgressBar = False) -> pv.PolyData:
    """Push a field to another mesh through a map (paper Lemma 2.4, Fig. 5).

    Parameters
    ----------
    mesh : pyvista.PolyData
        The source surface, holding the field.
    target : pyvista.PolyData
        Any connectivity.
    field : str or array_like, shape (n_cells, 3), optional
        Cell vectors on ``mesh``; default its active cell vectors.
    correspondence : array_like of int, shape (mesh.n_points,)
        For each point of ``mesh``, the point of ``target`` it maps to (e.g. the shared files
        ``camel-3_to_1`` and ``lion2cat`` are in this form).
    method : {"pushforward", "potentials", "operator", "differential"}
        ``"pushforward"`` (default): Lemma 2.4 as the push-forward ``dT(V)`` for any smooth map,
        isometric or not: ``D_V`` applied to the map's coordinate functions (low-passed in the
        source's eigenbasis, which removes the map's noise), moved to the target (see
        :func:`fvfviz.core.maps.pushforward_field`). ``"potentials"``: the field's Hodge
        potentials transported as functions by the functional map, ``∇(g ∘ T) ↦ ∇g``: right for
        (near-)isometries only. ``"operator"``: the paper's literal fit of the target's basis
        operators to ``C⁻¹ D_1 C`` (regularized; ill-posed on real maps, kept for comparison).
        ``"differential"``: the piecewise-affine differential of the raw map (the paper's noisier
        baseline).
    n_functions : int, default: 200
        N_f on both meshes: the transported potentials live in this many eigenfunctions (a
        camel's coordinate functions need about 200 for a 0.9 cosine).
    n_basis_fields : int, default: 100
        N_D on both meshes.
    basis : {"gradient", "hodge"}
        Vector-field basis (see :func:`fvfviz.core.vector_field_basis`).
    name : str, default: "transported"
        Name of the output cell array on the target.
    cache : SpaceCache, directory or None
        Where bases are kept (default: in memory, shared); a directory keeps them on disk.
    progress_bar : bool or callable, default: False
        Report the long steps: True for bars on stderr, or a callable receiving each progress
        line.

    Returns
    -------
    pyvista.PolyData
        A copy of ``target`` with cell array ``name`` (active vectors); for the spectral methods
        field data ``name + "_residual"`` (Lemma 2.4's relative residual on the low-frequency
        block), ``name + "_map_distortion"``, ``name + "_map_conditioning"`` and
        ``name + "_map_coverage"`` (see :class:`fvfviz.core.maps.MapQuality`). A
        :class:`TransportQualityWarning` is raised when the map tears or collapses the shape.

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> from scipy.spatial import cKDTree
    >>> import fvfviz
    >>> a = pv.Sphere(theta_resolution=30, phi_resolution=30)
    >>> b = pv.Sphere(theta_resolution=24, phi_resolution=36)  # other connectivity
    >>> a.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], a.cell_centers().points)
    >>> corr = cKDTree(b.points).query(a.points)[1]  # each point of a -> a point of b
    >>> out = a.fvf_transport(b, "rot", correspondence=corr)
    >>> out.active_vectors_name
    'transported'
    """
    mesh = _bridge.as_polydata(mesh)
    target = _bridge.as_polydata(target, name="target")
    return _apply("transport", [mesh, target], {"field": field, "correspondence": correspondence},
                  locals(), cache=cache, progress_bar=progress_bar)


def design(mesh: pv.PolyData, *, directions: Sequence = (), zeros: Sequence = (),
           killing: float = 0.0, symmetries: Sequence = (), antisymmetries: Sequence = (),
           singularities: Sequence = (), direction_weight: float = 1.0,
           zero_weight: float = 1.0, singularity_weight: float = 1.0,
           singularity_radius: float | None = None, smoothness: float | None = None,
           method: str = "auto", n_functions: int = 100,
           n_basis_fields: int = 100, basis: str = "gradient", name: str = "design",
           inplace: bool = False, cache: Any = _DEFAULT, progress_bar: ProgressBar = False
           ) -> pv.PolyData:
    """Design a vector field with any mix of constraints (Section 5): the paper's one
    least-squares solve in the field basis, or, for prescribed singularities, the smoothest
    field that has exactly them.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    directions : sequence of (location, vector)
        ``location`` is a cell id or a 3-D point (the nearest face is used); ``vector`` is the
        wanted field there (projected on the face).
    zeros : sequence of int or 3-D points
        The field vanishes around these points (a zero is not a singularity: the field may
        keep its direction through it; use ``singularities`` for a prescribed index).
    singularities : sequence of (location, kind)
        ``location`` a point id or a 3-D point (nearest vertex); ``kind`` one of ``"source"``,
        ``"sink"``, ``"vortex"``, ``"clockwise vortex"`` (index +1) or ``"saddle"`` (index -1).
        With ``method="connection"`` (the default when nothing only the basis imposes is
        given) the field has exactly these singularities, with their kind, and no others: on
        a closed piece whose indices do not sum to its Euler characteristic the missing ones
        are added where they cost least (field data ``name + "_forced_points"``). With
        ``method="basis"`` the field winds like the model around the point at
        ``singularity_radius`` (default: a quarter of the shortest wavelength of the basis
        fields) and vanishes there. Check the result with :func:`singularities`.
    killing : float
        Weight of the Killing term ``‖D_V Λ - Λ D_V‖``.
    symmetries, antisymmetries : sequence
        ``‖D_V S ∓ S D_V‖`` terms. Each item is a spec ``{"reflection": normal}`` or
        ``{"rotation": axis, "angle": radians}`` (optional ``"center"``), a
        :class:`fvfviz.core.SelfMap`, or an N_f × N_f functional map; or ``(item, weight)``.
    direction_weight, zero_weight, singularity_weight : float
    singularity_radius : float, optional
        World units (default: from the basis' shortest wavelength, measured along geodesic
        circles, so it also works on thin parts).
    smoothness : float, optional
        Weight of the smoothness energy ``Σ (λ_i/λ_max)² a_i²`` of the field's coefficients
        (the basis fields are unit Hodge eigenfields: it penalizes oscillation, which keeps a
        design from carrying ± pairs of spurious singular points); default 10 when
        ``singularities`` are prescribed, else 0.
    method : {"auto", "connection", "basis"}, default: "auto"
        ``"connection"``: the smoothest unit field (least Dirichlet energy of its angle) of a
        trivial connection with exactly the prescribed singularities (Crane et al. 2010),
        rotated to meet the kinds and directions; singularities and directions only, the
        basis options unused, the norm falls to 0 at the singularities. ``"basis"``: the
        paper's least squares in the field basis, every term. ``"auto"``: connection when
        singularities are given without zeros, killing or symmetry terms, else basis.
    n_functions, n_basis_fields : int, default: 100
        N_f and N_D (method basis).
    basis : {"gradient", "hodge"}
        Vector-field basis (see :func:`fvfviz.core.vector_field_basis`).
    name : str, default: "design"
        Name of the output cell array.
    inplace : bool, default: False
        Add the arrays to ``mesh`` itself instead of a copy.
    cache : SpaceCache, directory or None
        Where bases are kept (default: in memory, shared); a directory keeps them on disk.
    progress_bar : bool or callable, default: False
        Report the long steps: True for bars on stderr, or a callable receiving each progress
        line.

    Returns
    -------
    pyvista.PolyData
        Cell array ``name`` (default ``"design"``, active vectors), field data
        ``name + "_residual"`` and ``name + "_method"`` (the method that ran). If every
        constraint is homogeneous (no non-zero direction) the field has unit L2 norm.

    Examples
    --------
    >>> import pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere(theta_resolution=30, phi_resolution=30)
    >>> out = s.fvf_design(zeros=[(0, 0, 0.5), (0, 0, -0.5)], killing=1.0)  # a rotation about z
    >>> v = out.cell_data["design"]
    >>> bool(abs(v[:, 2]).max() < 0.1 * abs(v).max())
    True
    """
    return _apply("design", mesh, {}, locals(), inplace=inplace, cache=cache,
                  progress_bar=progress_bar)


def joint_design(meshes: Sequence[pv.PolyData], constraints: Sequence[dict],
                 couplings: Sequence[tuple[int, int, ArrayLike, float]], *,
                 n_functions: int = 100, n_basis_fields: int = 100, basis: str = "gradient",
                 name: str = "design", cache: Any = _DEFAULT, progress_bar: ProgressBar = False
                 ) -> list[pv.PolyData]:
    """Design fields on several meshes at once, coupled by maps (paper Section 5.3, Fig. 12).

    Parameters
    ----------
    meshes : sequence of pyvista.PolyData
    constraints : sequence of dict
        Keyword arguments of :func:`design` (``directions``, ``zeros``, ``killing``, ...) per mesh.
    couplings : sequence of (i, j, correspondence_ij, weight)
        ``correspondence_ij`` maps each point of mesh ``i`` to a point of mesh ``j``; the
        coupling term is ``‖D_i C - C D_j‖`` with ``C`` its functional map.
    n_functions, n_basis_fields : int, default: 100
        N_f and N_D on every mesh.
    basis : {"gradient", "hodge"}
        Vector-field basis (see :func:`fvfviz.core.vector_field_basis`).
    name : str, default: "design"
        Name of the output cell array on each mesh.
    cache : SpaceCache, directory or None
        Where bases are kept (default: in memory, shared); a directory keeps them on disk.
    progress_bar : bool or callable, default: False
        Report the long steps: True for bars on stderr, or a callable receiving each progress
        line.

    Returns
    -------
    list of pyvista.PolyData
        Copies of the meshes with cell array ``name`` (active vectors).

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> from scipy.spatial import cKDTree
    >>> import fvfviz
    >>> a = pv.Sphere(theta_resolution=30, phi_resolution=30)
    >>> b = pv.Sphere(theta_resolution=24, phi_resolution=36)
    >>> corr = cKDTree(b.points).query(a.points)[1]
    >>> d = np.cross([0.0, 0.0, 1.0], a.cell_centers().points[5])
    >>> outs = fvfviz.joint_design([a, b], [{"directions": [(5, d)], "killing": 1.0},
    ...                                     {"killing": 1.0}], [(0, 1, corr, 1.0)])
    >>> [o.active_vectors_name for o in outs]
    ['design', 'design']
    """
    polys = [_bridge.as_polydata(m, name=f"meshes[{k}]") for k, m in enumerate(meshes)]
    return _apply("joint_design", polys, {}, locals(), cache=cache,
                  progress_bar=progress_bar)


def symmetrize(mesh: pv.PolyData, f: ArrayLike | str, *, field: ArrayLike | str | None = None,
               tol: float = 0.02, n_functions: int = 100, name: str = "symmetrized",
               inplace: bool = False, cache: Any = _DEFAULT) -> pv.PolyData:
    """Symmetrize a function: project it on the numerical kernel of ``D_V`` (paper Fig. 10).

    With ``V`` an (approximate) Killing field, the kernel holds the functions invariant under its
    flow, so the result is ``f`` averaged along the flow lines.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    f : str or array_like, shape (n_points,)
        The function (point array name or values).
    field : str or array_like, shape (n_cells, 3), optional
        The field ``V`` (default: the active cell vectors).
    tol : float, default: 0.02
        Singular values of ``D_V`` below ``tol`` times the largest span the kernel.
    n_functions : int, default: 100
        N_f.
    name : str, default: "symmetrized"
        Name of the output point array.
    inplace : bool, default: False
        Add the arrays to ``mesh`` itself instead of a copy.
    cache : SpaceCache, directory or None
        Where bases are kept (default: in memory, shared).

    Returns
    -------
    pyvista.PolyData
        Point array ``name`` and field data ``name + "_kernel_dim"``.

    Examples
    --------
    Under the rotation about z, the symmetrized function depends on z only.

    >>> import numpy as np, pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    >>> s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    >>> s.point_data["f"] = (s.points[:, 0] > 0.3).astype(float)
    >>> out = s.fvf_symmetrize("f", field="rot")
    >>> ring = np.abs(s.points[:, 2] - s.points[100, 2]) < 1e-6  # one latitude circle
    >>> bool(np.ptp(out["symmetrized"][ring]) < 0.05)
    True
    """
    return _apply("symmetrize", mesh, {"f": f, "field": field}, locals(),
                  inplace=inplace, cache=cache)


def self_map(mesh: pv.PolyData, *, reflection_normal: ArrayLike | None = None,
             rotation_axis: ArrayLike | None = None, angle: float = math.pi,
             center: ArrayLike | None = None, n_functions: int = 100, name: str = "self_map",
             inplace: bool = False, cache: Any = _DEFAULT) -> pv.PolyData:
    """A user-given reflection or rotation as a point map, with its quality.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    reflection_normal : array_like, shape (3,), optional
        Normal of the mirror plane (through ``center``).
    rotation_axis : array_like, shape (3,), optional
        Axis of the rotation (through ``center``); give exactly one of the two.
    angle : float, default: π
        Rotation angle in radians.
    center : array_like, shape (3,), optional
        A point of the plane or axis (default: the area-weighted centroid).
    n_functions : int, default: 100
        N_f of the functional map.
    name : str, default: "self_map"
        Name of the output point array.
    inplace : bool, default: False
        Add the arrays to ``mesh`` itself instead of a copy.
    cache : SpaceCache, directory or None
        Where bases are kept (default: in memory, shared).

    Returns
    -------
    pyvista.PolyData
        Point array ``name`` (the matched point of each point's image; -1 for unused points),
        field data ``name + "_mean_distance"`` (in mean edge lengths) and
        ``name + "_orthogonality_error"`` (of its N_f × N_f functional map).

    Examples
    --------
    >>> import pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere(theta_resolution=40, phi_resolution=40)
    >>> out = s.fvf_self_map(reflection_normal=[0.0, 0.0, 1.0], center=[0, 0, 0])
    >>> bool(out.field_data["self_map_mean_distance"][0] < 0.01)
    True
    """
    return _apply("self_map", mesh, {}, locals(), inplace=inplace, cache=cache)


def gradient(mesh: pv.PolyData, f: ArrayLike | str, *, rotated: bool = False,
             name: str | None = None, inplace: bool = False) -> pv.PolyData:
    """The surface gradient ``∇f`` of a point scalar (piecewise linear), or ``N × ∇f``.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    f : str or array_like, shape (n_points,)
    rotated : bool, default: False
        ``N × ∇f`` (a divergence-free field along the level sets of ``f``).
    name : str, optional
        Default ``"gradient"`` or ``"rotated_gradient"``.
    inplace : bool, default: False
        Add the array to ``mesh`` itself instead of a copy.

    Returns
    -------
    pyvista.PolyData
        Cell array ``name`` (pointwise, tangent to the cells; active vectors).

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> import fvfviz
    >>> plane = pv.Plane(i_resolution=4, j_resolution=4).triangulate()
    >>> g = plane.fvf_gradient(2.0 * plane.points[:, 0])["gradient"]
    >>> bool(np.allclose(g, [2.0, 0.0, 0.0]))
    True
    """
    return _apply("gradient", mesh, {"f": f}, locals(), inplace=inplace)


def singularities(mesh: pv.PolyData, field: ArrayLike | str | None = None, *,
                  name: str = "singularity_index", inplace: bool = False) -> pv.PolyData:
    """Singular points of a per-cell field and their indices (the discrete index of each
    vertex: the field's turn around its one-ring, corrected by the angle defect; see
    :mod:`fvfviz.core.singularities`).

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    field : str or array_like, shape (n_cells, 3), optional
        Cell vectors (name or values); default: the active cell vectors.
    name : str, default: "singularity_index"
        Name of the output point array (and prefix of the field data).
    inplace : bool, default: False
        Add the arrays to ``mesh`` itself instead of a copy.

    Returns
    -------
    pyvista.PolyData
        Point array ``name`` (int: +1 sources, sinks, vortices; -1 saddles; 0 elsewhere and on
        the boundary), field data ``name + "_total"`` (the Euler characteristic on a closed
        surface, by Poincaré–Hopf) and ``name + "_points"`` (the singular points' ids).

    Examples
    --------
    >>> import numpy as np, pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere(theta_resolution=30, phi_resolution=30)
    >>> s.cell_data["rot"] = np.cross([0.0, 0.0, 1.0], s.cell_centers().points)
    >>> out = s.fvf_singularities("rot")
    >>> int(out.field_data["singularity_index_total"][0]), np.abs(out.points[out.field_data[
    ...     "singularity_index_points"], 2]).round(3).tolist()
    (2, [0.5, 0.5])
    """
    return _apply("singularities", mesh, {"field": field}, locals(), inplace=inplace)



def hodge(mesh: pv.PolyData, field: ArrayLike | str | None = None, *, name: str = "hodge",
          inplace: bool = False) -> pv.PolyData:
    """The Helmholtz–Hodge decomposition ``V = ∇u + N × ∇v + h`` of a per-cell field
    (Polthier & Preuss 2003; see :mod:`fvfviz.core.hodge`).

    ``u`` is piecewise linear, ``v`` piecewise linear non-conforming (values at the edge
    midpoints); the three parts are L2-orthogonal, and on a closed surface of genus g the
    harmonic part ``h`` lies in a space of dimension 2g (zero on a sphere). On a mesh with
    boundary ``u`` is free and ``v`` is 0 at the boundary (``h`` then has no flux through it).

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    field : str or array_like, shape (n_cells, 3), optional
        Cell vectors (name or values); default: the active cell vectors.
    name : str, default: "hodge"
        Prefix of the output arrays.
    inplace : bool, default: False
        Add the arrays to ``mesh`` itself instead of a copy.

    Returns
    -------
    pyvista.PolyData
        Point arrays ``name + "_u"``, ``name + "_v"`` (the potentials), cell arrays
        ``name + "_gradient"`` (active vectors), ``name + "_cogradient"`` and
        ``name + "_harmonic"``, field data ``name + "_energy"`` (each part's share of the L2
        energy).

    Examples
    --------
    On a sphere a gradient plus a rotated gradient splits back into its two parts, with no
    harmonic part.

    >>> import numpy as np, pyvista as pv
    >>> import fvfviz
    >>> s = pv.Sphere(theta_resolution=30, phi_resolution=30)
    >>> g = s.fvf_gradient(s.points[:, 0])["gradient"]
    >>> r = s.fvf_gradient(s.points[:, 2], rotated=True)["rotated_gradient"]
    >>> out = s.fvf_hodge(g + r)
    >>> np.round(out.field_data["hodge_energy"], 2).tolist()
    [0.5, 0.5, 0.0]
    """
    return _apply("hodge", mesh, {"field": field}, locals(), inplace=inplace)


def topology(mesh: pv.PolyData, field: ArrayLike | str | None = None, *,
             center_tolerance: float = 0.1, separatrices: bool = True, step: float = 1.0,
             end_radius: float = 2.0, max_length: float = 2.0) -> pv.PolyData:
    """The topology of a per-cell field: its critical points by kind and the separatrices of
    its saddles, as a new PolyData (see :mod:`fvfviz.core.topology`).

    The critical points are the field's singular vertices (non-zero discrete index), each
    placed where the field's linear model vanishes in a face around it (else at the vertex),
    and classified from the Jacobian fitted on its two-ring. From each saddle four
    separatrices (exact flow lines of the per-cell field) leave along ± the unstable
    eigenvector (forward) and ± the stable one (backward).

    Parameters
    ----------
    mesh : pyvista.PolyData
        A surface.
    field : str or array_like, shape (n_cells, 3), optional
        Cell vectors (name or values); default: the active cell vectors.
    center_tolerance : float, default: 0.1
        A center where ``|Re λ| <= center_tolerance |λ|``, a node (source, sink) where
        ``|Im λ| <= center_tolerance |λ|``, else a spiral.
    separatrices : bool, default: True
        Trace the separatrices (False: the critical points only).
    step : float, default: 1.0
        Distance of a separatrix's seed from its saddle, in mean edge lengths.
    end_radius : float, default: 2.0
        A separatrix ends within this distance of a critical point, in mean edge lengths.
    max_length : float, default: 2.0
        Length bound of a separatrix, in bounding-box diagonals.

    Returns
    -------
    pyvista.PolyData
        A new point and line set: one vertex cell per critical point (the first points), with
        point arrays ``kind`` (0 source, 1 sink, 2 saddle, 3 center, 4 spiral source, 5 spiral
        sink; -1 on the lines' points; active scalars), ``index``, ``eigenvalues`` and
        ``eigenvalues_imag`` (shape (n_points, 2)) and ``critical_point``; one line cell per
        separatrix, with cell arrays ``saddle``, ``direction`` (+1 unstable, -1 stable),
        ``end_kind`` (a kind code, 6 boundary, 7 length bound, 8 stalled), ``end_point`` and
        ``length``; field data ``kind_names``, ``index_total``, ``kind_counts`` and
        ``n_separatrices``.

    Examples
    --------
    The gradient of ``f = xyz`` on the sphere: 4 sources (minima), 4 sinks (maxima), 6 saddles
    with 4 separatrices each, and indices summing to 2.

    >>> import numpy as np
    >>> import fvfviz
    >>> s = fvfviz.datasets.sphere(3)
    >>> g = s.fvf_gradient(np.prod(s.points, axis=1))["gradient"]
    >>> out = s.fvf_topology(g)
    >>> out.field_data["kind_counts"].tolist(), int(out.field_data["index_total"][0])
    ([4, 4, 6, 0, 0, 0], 2)
    >>> int(out.field_data["n_separatrices"][0])
    24
    """
    return _apply("topology", mesh, {"field": field}, locals())


def core_mesh(mesh: pv.PolyData) -> CoreMesh:
    """The numerical core's view of a PolyData, for work beyond the filters (``fvfviz.core``).

    The filters triangulate polygons and strips, merge texture-seam duplicates, drop unused
    points and apply two lossless fixes (see :class:`MeshFixWarning`); the result's ``.tri`` is
    that :class:`fvfviz.core.TriMesh`. It converts between the numberings:
    ``vertex_values``/``face_vectors`` (the input's point values / cell vectors to the core's
    vertices / triangles) and ``point_values``/``cell_vectors`` (back).

    Parameters
    ----------
    mesh : pyvista.PolyData or UnstructuredGrid
        A surface (its surface is used).

    Raises
    ------
    ValueError, TypeError
        As the filters do, for input that is not a valid surface.
    """
    return _bridge.bridge(_bridge.as_polydata(mesh))


# --------------------------------------------------------------------------------------------
# accessor registration: mesh.fvf_<name>(...)

def _register_all() -> None:
    # Registered once, when this module is first imported (directly or through PyVista's
    # entry points). Do not call pv.registered_accessors() here: it resolves pending entry
    # points, re-entering this import.
    for func in (akvf, flow, lie_bracket, covariant_derivative, transport, design, symmetrize,
                 self_map, singularities, gradient, hodge, topology):
        _accessors.register(func)


_register_all()


#: Largest ``merge_tolerance`` of :func:`repair` (a fraction of the bounding-box diagonal).
MAX_MERGE_TOLERANCE = 1e-2


def repair(mesh: pv.PolyData, *, merge_tolerance: float = 1e-9, orient: bool = True,
           split_nonmanifold: bool = True, fill_holes: int = 0) -> pv.PolyData:
    """Repair a surface for the FVF filters (see :mod:`fvfviz.core.repair` for the steps).

    Merges close vertices, removes degenerate, duplicated and non-manifold-edge faces, orients
    faces consistently, splits non-manifold vertices and drops unused points. The input's point
    and cell arrays are carried over.

    Parameters
    ----------
    mesh : pyvista.PolyData or UnstructuredGrid
    merge_tolerance : float, default: 1e-9
        Merge vertices closer than this fraction of the bounding-box diagonal.
    orient : bool, default: True
        Orient the faces of each component consistently.
    split_nonmanifold : bool, default: True
        Split vertices whose faces form several fans (bow-ties).
    fill_holes : int, default: 0
        Also fill every hole bounded by at most this many edges, with triangles refined to the
        mean edge length (PyMeshLab, the ``[mesh]`` extra); 0 fills none. New points and cells
        get NaN (float arrays) or -1 (integer arrays) in the carried-over arrays.

    Returns
    -------
    pyvista.PolyData
        Triangles, with point array ``fvf_input_point`` and cell array ``fvf_input_cell`` (where
        each came from in the input), and field data ``fvf_repair_<step>`` counts and
        ``fvf_repair_summary``.

    Examples
    --------
    >>> import pyvista as pv
    >>> import fvfviz
    >>> cube = pv.Cube().clean()  # quads
    >>> out = cube.fvf_repair()
    >>> out.is_all_triangles, out.n_cells
    (True, 12)
    """
    from .core.repair import repair_mesh

    mesh = _bridge.as_polydata(mesh)
    n_polys = mesh.GetNumberOfPolys() + mesh.GetNumberOfStrips()
    if mesh.n_cells == 0 or n_polys == 0:
        raise ValueError("the mesh has no polygons to repair (a point cloud or a line set).")
    if isinstance(merge_tolerance, bool) or not isinstance(merge_tolerance, (int, float, np.number)):
        raise TypeError(f"merge_tolerance must be a number, got {type(merge_tolerance).__name__}.")
    if not 0 <= merge_tolerance <= MAX_MERGE_TOLERANCE:
        raise ValueError(f"merge_tolerance is a fraction of the bounding-box diagonal, between 0 "
                         f"and {MAX_MERGE_TOLERANCE:g} (larger merges distinct vertices and "
                         f"collapses the surface); got {merge_tolerance!r}. Typical: 1e-9 to 1e-5.")
    _bridge.check_connectivity(mesh)
    faces, cell_of_tri = triangulate(mesh)
    v, f, rep = repair_mesh(np.asarray(mesh.points, float), faces,
                            merge_tolerance=merge_tolerance, orient=orient,
                            split_nonmanifold=split_nonmanifold)
    if f.shape[0] == 0:
        raise ValueError(f"repair removed every face ({rep.summary()}); the input has no valid "
                         "surface at this merge_tolerance.")
    in_point = rep.vertex_to_input
    in_cell = cell_of_tri[rep.face_to_input]
    summary = rep.summary()
    counts = rep.counts()
    if not isinstance(fill_holes, (int, np.integer)) or isinstance(fill_holes, bool):
        raise TypeError(f"fill_holes must be an int (edges), got {type(fill_holes).__name__}.")
    if fill_holes:
        from .meshing import close_holes

        v2, f2, counts["filled_holes"] = close_holes(v, f, int(fill_holes))
        if not (np.array_equal(v2[:len(v)], v) and np.array_equal(f2[:len(f)], f)):
            raise RuntimeError("hole filling renumbered the mesh; please report this.")
        in_point = np.concatenate([in_point, np.full(len(v2) - len(v), -1)])
        in_cell = np.concatenate([in_cell, np.full(len(f2) - len(f), -1)])
        v, f = v2, f2
        summary += f"; filled {counts['filled_holes']} hole(s)"
    out = _bridge.polydata(v, f)
    for data, target, index in ((mesh.point_data, out.point_data, in_point),
                                (mesh.cell_data, out.cell_data, in_cell)):
        for k, arr in data.items():
            target[k] = _take_or_missing(np.asarray(arr), index)
    out.point_data["fvf_input_point"] = in_point
    out.cell_data["fvf_input_cell"] = in_cell
    for k, n in counts.items():
        out.field_data[f"fvf_repair_{k}"] = np.array([n])
    out.field_data["fvf_repair_summary"] = [summary]
    return out


def _take_or_missing(values: NDArray, index: NDArray) -> NDArray:
    """``values[index]``, with NaN (float), -1 (integer) or the zero value where ``index < 0``."""
    out = values[np.maximum(index, 0)]
    gone = index < 0
    if gone.any():
        out = out.astype(np.float64) if np.issubdtype(out.dtype, np.floating) else out.copy()
        out[gone] = np.nan if np.issubdtype(out.dtype, np.floating) else (
            -1 if np.issubdtype(out.dtype, np.signedinteger) else 0)
    return out



_accessors.register(repair)
