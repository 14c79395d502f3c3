"""Operations that make a vector field: approximately Killing fields, design (one mesh or
several coupled), gradients."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from .. import core as fc
from ..core import dec
from ..core._types import FloatArray
from ..core.singularities import SINGULARITY_KINDS
from ..core.surface import Surface
from . import _common as c
from .spec import Context, Input, Operation, Option, Output, Result, Spec, warn

__all__ = ["AKVF", "DESIGN", "GRADIENT", "JOINT_DESIGN"]

#: akvf_0 living on a connected piece with less than this fraction of the area is flagged.
AKVF_SMALL_PIECE = 0.05


def _support(surface: Surface, V: FloatArray) -> tuple[int, float]:
    """The connected component holding most of a field's L2 energy, and its share of the area."""
    a = dec.face_areas(surface.tri)
    comp = surface.tri.face_components
    energy = np.bincount(comp, weights=a * np.einsum("ij,ij->i", V, V))
    k = int(np.argmax(energy))
    return k, float(a[comp == k].sum() / a.sum())


def _akvf(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    res = Result()
    n = o["n_fields"]
    if o["method"] == "killing_energy":
        F, resid = fc.killing_baseline(surface.tri, n)
        fields = list(F)
    else:
        nf, nd = c.sizes(surface, o["n_functions"], o["n_basis_fields"], o["basis"])
        if nf < fc.min_functions_for(nd):  # checked before any eigen-solve
            raise ValueError(
                f"n_functions={o['n_functions']} is too small for {nd} basis fields"
                + (f" (the mesh has {surface.tri.n_vertices} vertices)"
                   if nf < o["n_functions"] else "")
                + f": the commutator with the Laplacian has only N_f(N_f-1) = {nf * (nf - 1)} "
                f"entries, so some field has residual 0 on any shape. Use n_functions >= "
                f"{fc.min_functions_for(nd)} or fewer basis fields (n_basis_fields).")
        space = c.space(surface, o, ctx)
        if n > space.n_basis_fields:
            raise ValueError(f"n_fields={n} exceeds the basis size {space.n_basis_fields}; "
                             "raise n_basis_fields.")
        coeffs, resid = fc.akvf(space, n)
        fields = [space.field(x) for x in coeffs]
        c.record_sizes(res, space)
        if resid[0] > c.AKVF_RESIDUAL_WARN:
            warn(f"the best AKVF has a relative commutator residual of {resid[0]:.2f} (> "
                 f"{c.AKVF_RESIDUAL_WARN}): the surface has no near-isometric flow, so akvf_0 is "
                 "only the least non-Killing field. Larger bases (n_functions, n_basis_fields) "
                 "help only if the residual falls with them.", c.AKVFQualityWarning)
        support = [_support(surface, V) for V in fields]
        res.field_data["akvf_component"] = np.array([k for k, _ in support], dtype=np.int64)
        res.field_data["akvf_component_area"] = np.array([a for _, a in support])
        comp, area = support[0]
        if surface.tri.n_components > 1 and area < AKVF_SMALL_PIECE:
            warn(f"akvf_0 lives on a small piece: component {comp} of "
                 f"{surface.tri.n_components}, {area:.2%} of the surface area (a small piece that "
                 "the eigenbasis resolves with a few functions looks Killing). Select the "
                 "component you mean first (mesh.connectivity('largest') or "
                 "mesh.split_bodies()); akvf_component tells where each field lives.",
                 c.AKVFQualityWarning)
    for k, V in enumerate(fields):
        res.cell_data[f"akvf_{k}"] = surface.cell_vectors(V)
    res.field_data["akvf_residuals"] = np.asarray(resid, dtype=np.float64)
    res.active_vectors = "akvf_0"
    return res


AKVF = Operation(Spec(
    name="akvf", label="FVF AKVF", positional=("n_fields",),
    summary="Approximately Killing vector fields: the fields whose operators commute best with "
            "the Laplace-Beltrami operator (paper Section 5.2).",
    options=(
        Option("n_fields", "int", 1, "How many fields, in order of their Killing residual.",
               minimum=1, label="Number Of Fields"),
        *c.SPACE_OPTIONS,
        Option("method", "str", "fvf",
               "fvf: the operators that commute best with the Laplacian (this paper); "
               "killing_energy: the smallest eigen-1-forms of the discrete Killing energy "
               "(Ben-Chen et al. 2010; the basis sizes are unused).",
               choices=("fvf", "killing_energy")),
    ),
    outputs=(
        Output("akvf_{k}", "cell", "The fields (unit L2 norm over the surface), active vectors "
                                   "akvf_0."),
        Output("akvf_residuals", "field", "Relative commutator residual of each field, "
                                          "ascending (Killing energy for the baseline)."),
        Output("akvf_component", "field", "The connected piece holding most of each field's "
                                          "energy (method fvf)."),
        Output("akvf_component_area", "field", "That piece's share of the area (method fvf)."),
    ),
    uses_space=True), _akvf)


# -- design ------------------------------------------------------------------------------------

def _weighted(items: Sequence[Any]) -> list[tuple[Any, float]]:
    out = []
    for it in items:
        if isinstance(it, tuple) and len(it) == 2 and isinstance(it[1], (int, float)):
            out.append((it[0], float(it[1])))
        else:
            out.append((it, 1.0))
    return out


def self_map_of(surface: Surface, space: fc.FVFSpace, spec: Any) -> FloatArray:
    """A symmetry given as ``{"reflection": normal}`` / ``{"rotation": axis, "angle": a}``
    (optional ``"center"``), a :class:`~fvfviz.core.SelfMap` or an N_f × N_f functional map →
    the functional map."""
    if isinstance(spec, fc.SelfMap):
        return spec.fmap
    if isinstance(spec, dict):
        unknown = set(spec) - {"reflection", "rotation", "angle", "center"}
        if unknown or ("reflection" in spec) == ("rotation" in spec):
            raise ValueError("a symmetry must be {'reflection': normal} or {'rotation': axis, "
                             f"'angle': radians}}, optionally with 'center'; got keys {sorted(spec)}.")
        sm = fc.self_map(surface.tri, space.lb, reflection_normal=spec.get("reflection"),
                         rotation_axis=spec.get("rotation"), angle=spec.get("angle", math.pi),
                         center=spec.get("center"))
        return sm.fmap
    arr = np.asarray(spec, dtype=np.float64)
    if arr.shape != (space.n_functions, space.n_functions):
        raise ValueError(f"a symmetry must be a dict, a SelfMap or an ({space.n_functions}, "
                         f"{space.n_functions}) functional map; got shape {arr.shape}.")
    return arr


def _sequence(value: Any, name: str) -> list[Any]:
    if value is None:
        return []
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple, np.ndarray)):
        raise TypeError(f"{name} must be a sequence (list or tuple), got {type(value).__name__}.")
    return list(value)


def _whole(value: Any, what: str) -> int:
    """An id given as a number: whole numbers only (1.5 is not a cell)."""
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{what} must be an integer id, got {value!r}.")
    x = float(value)
    if not x.is_integer():
        raise ValueError(f"{what} must be a whole number (an id), got {value!r}.")
    return int(x)


def design_constraints(surface: Surface, space: fc.FVFSpace | None, o: dict[str, Any]
                       ) -> dict[str, Any]:
    """The core's :func:`~fvfviz.core.design` keywords from the operation's options, with
    locations given as input cell/point ids or 3-D points (the nearest face / vertex, which
    must lie within a few edge lengths of the surface)."""
    tri = surface.tri
    face_tree: cKDTree | None = None  # built on first use, once
    vertex_tree: cKDTree | None = None
    reach = 3.0 * tri.mean_edge_length

    def near(dist: float, p: FloatArray, what: str) -> None:
        if dist > reach:
            raise ValueError(f"the {what} at {p.tolist()} is {dist:.3g} from the surface (more "
                             f"than 3 mean edge lengths, {reach:.3g}): give a point on the surface "
                             "or an id.")

    dirs: list[tuple[int, FloatArray]] = []
    for item in _sequence(o["directions"], "directions"):
        if not (isinstance(item, (tuple, list)) and len(item) == 2):
            raise ValueError("each direction must be (location, vector): a cell id or a 3-D point, "
                             f"and a 3-vector; got {item!r}.")
        loc, vec = item
        if np.isscalar(loc):
            cell = _whole(loc, "a direction's cell")
            if not 0 <= cell < surface.n_cells:
                raise ValueError(f"direction at cell {cell}: cells are 0..{surface.n_cells - 1}.")
            faces = np.flatnonzero(surface.face_to_cell == cell)
        else:
            p = np.asarray(loc, dtype=np.float64)
            if p.shape != (3,) or not np.isfinite(p).all():
                raise ValueError(f"a direction's location must be a cell id or a finite 3-D point, "
                                 f"got {loc!r}.")
            if face_tree is None:
                face_tree = cKDTree(tri.vertices[tri.faces].mean(axis=1))
            dist, face = face_tree.query(p)
            near(float(dist), p, "direction")
            faces = np.array([int(face)])
        v = np.asarray(vec, dtype=np.float64)
        if v.shape != (3,) or not np.isfinite(v).all():
            raise ValueError(f"a direction's vector must be three finite numbers, got {vec!r}.")
        dirs.extend((int(f), v) for f in faces)

    def vertex_of(z: Any, what: str) -> int:
        nonlocal vertex_tree
        if np.isscalar(z):
            pid = _whole(z, f"a {what}'s point")
            if not 0 <= pid < surface.n_points or surface.point_to_vertex[pid] < 0:
                raise ValueError(f"{what} at point {pid}: not a point of the surface.")
            return int(surface.point_to_vertex[pid])
        p = np.asarray(z, dtype=np.float64)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise ValueError(f"a {what}'s location must be a point id or a finite 3-D point, got {z!r}.")
        if vertex_tree is None:
            vertex_tree = cKDTree(tri.vertices)
        dist, v = vertex_tree.query(p)
        near(float(dist), p, what)
        return int(v)

    zs = [vertex_of(z, "zero") for z in _sequence(o["zeros"], "zeros")]
    sings: list[tuple[int, str]] = []
    for item in _sequence(o["singularities"], "singularities"):
        if not (isinstance(item, (tuple, list)) and len(item) == 2 and isinstance(item[1], str)):
            raise ValueError("each singularity must be (location, kind) with kind one of "
                             f"{sorted(SINGULARITY_KINDS)}; got {item!r}.")
        if item[1] not in SINGULARITY_KINDS:
            raise ValueError(f"singularity kind must be one of {sorted(SINGULARITY_KINDS)}, got "
                             f"{item[1]!r}.")
        sings.append((vertex_of(item[0], "singularity"), item[1]))
    sym = _weighted(_sequence(o["symmetries"], "symmetries"))
    anti = _weighted(_sequence(o["antisymmetries"], "antisymmetries"))

    def fmaps(items: list[tuple[Any, float]]) -> list[tuple[FloatArray, float]]:
        if items and space is None:
            raise ValueError("symmetry terms need the field basis: method='basis'.")
        return [(self_map_of(surface, space, s), w) for s, w in items] if space else []

    return {
        "directions": dirs, "zeros": zs, "killing": o["killing"],
        "symmetries": fmaps(sym), "antisymmetries": fmaps(anti),
        "singularities": sings, "direction_weight": o["direction_weight"],
        "zero_weight": o["zero_weight"], "singularity_weight": o["singularity_weight"],
        "singularity_radius": o["singularity_radius"], "smoothness": o["smoothness"],
    }


#: The constraint options of a design (one mesh's share of a joint design too).
CONSTRAINT_OPTIONS = (
    Option("directions", "object", (),
           "Sequence of (location, vector): a cell id or a 3-D point (the nearest face) and the "
           "wanted field there (projected on the face)."),
    Option("zeros", "object", (),
           "Point ids or 3-D points where the field vanishes (not a prescribed index)."),
    Option("singularities", "object", (),
           "Sequence of (location, kind): a point id or 3-D point and one of source, sink, "
           "vortex, clockwise vortex (index +1) or saddle (index -1)."),
    Option("killing", "float", 0.0, "Weight of the Killing term ||D_V L - L D_V||.", minimum=0,
           label="Killing Weight"),
    Option("symmetries", "object", (),
           "||D_V S - S D_V|| terms: {'reflection': normal} or {'rotation': axis, 'angle': a} "
           "(optional 'center'), a SelfMap or an N_f x N_f functional map; or (item, weight)."),
    Option("antisymmetries", "object", (), "||D_V S + S D_V|| terms, given like symmetries."),
    Option("direction_weight", "float", 1.0, "Weight of the direction constraints.", minimum=0),
    Option("zero_weight", "float", 1.0, "Weight of the zeros.", minimum=0),
    Option("singularity_weight", "float", 1.0, "Weight of the singularities.", minimum=0),
    Option("smoothness", "float", None,
           "Weight of the smoothness energy sum (lambda_i/lambda_max)^2 a_i^2 of the field's "
           "coefficients (default: 10 when singularities are prescribed, else 0).", minimum=0,
           optional=True),
    Option("singularity_radius", "float", None,
           "Radius of the prescribed winding around a singularity, in world units (default: "
           "from the basis' shortest wavelength).", minimum=0, minimum_exclusive=True,
           optional=True),
)


#: The design's terms that only the basis method (the paper's least squares) can impose.
BASIS_ONLY = ("zeros", "killing", "symmetries", "antisymmetries")


def _design_method(o: dict[str, Any]) -> str:
    """``"connection"`` or ``"basis"`` from the ``method`` option: ``auto`` takes the
    connection when singularities are prescribed and nothing only the basis can impose is."""
    basis_terms = [k for k in BASIS_ONLY if o[k]]
    if o["method"] == "connection":
        if basis_terms:
            raise ValueError(f"method='connection' imposes singularities and directions only; "
                             f"{', '.join(basis_terms)} need method='basis' (or 'auto').")
        return "connection"
    if o["method"] == "auto" and o["singularities"] and not basis_terms:
        return "connection"
    return "basis"


def _design(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    res = Result()
    method = _design_method(o)
    if method == "connection":
        # the locations resolved as for the basis (no space is needed for them)
        cons = design_constraints(surface, None, o)
        out = fc.connection_design(surface.tri, singularities=cons["singularities"],
                                   directions=cons["directions"])
        V = out.field
        resid = _direction_misfit(surface, V, cons["directions"])
        res.field_data[f"{o['name']}_forced_points"] = surface.vertex_to_point[out.forced]
    else:
        space = c.space(surface, o, ctx)
        coeffs, resid = fc.design(space, **design_constraints(surface, space, o))
        V = space.field(coeffs)
        c.record_sizes(res, space)
    res.vectors(o["name"], surface.cell_vectors(V))
    res.field_data[f"{o['name']}_residual"] = np.array([resid])
    res.field_data[f"{o['name']}_method"] = [method]
    return res


def _direction_misfit(surface: Surface, V: FloatArray,
                      directions: Sequence[tuple[int, FloatArray]]) -> float:
    """``‖V - t‖ / ‖t‖`` over the direction constraints (their tangential parts ``t``)."""
    if not directions:
        return 0.0
    n = dec.face_normals(surface.tri)
    faces = np.array([f for f, _ in directions])
    t = np.array([v for _, v in directions], dtype=np.float64)
    t -= np.einsum("ij,ij->i", t, n[faces])[:, None] * n[faces]
    return float(np.linalg.norm(V[faces] - t) / np.linalg.norm(t))


DESIGN = Operation(Spec(
    name="design", label="FVF Design",
    summary="Design a vector field from direction, zero, singularity, Killing and symmetry "
            "constraints in one least-squares solve (paper Section 5), or the smoothest field "
            "with exactly the prescribed singularities.",
    options=(*CONSTRAINT_OPTIONS,
             Option("method", "str", "auto",
                    "connection: the smoothest unit field with exactly the prescribed "
                    "singularities (a trivial connection; singularities and directions only, "
                    "the basis sizes unused); basis: the paper's least squares in the field "
                    "basis (every term); auto: connection when singularities are prescribed "
                    "without zeros, killing or symmetry terms, else basis.",
                    choices=("auto", "connection", "basis")),
             *c.SPACE_OPTIONS, c.name_option("design", "output cell array")),
    outputs=(Output("{name}", "cell", "The designed field (active vectors; unit L2 norm when "
                                      "every constraint is homogeneous)."),
             Output("{name}_residual", "field", "The least-squares residual (connection: the "
                                                "directions' relative misfit)."),
             Output("{name}_method", "field", "The method that ran (connection or basis)."),
             Output("{name}_forced_points", "field",
                    "Connection: the points given a singularity because a closed piece's "
                    "prescribed indices did not sum to its Euler characteristic.")),
    uses_space=True), _design)


def _joint_design(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> list[Result]:
    constraints = _sequence(o["constraints"], "constraints")
    if len(constraints) != len(surfaces):
        raise ValueError(f"give one constraints dict per mesh ({len(surfaces)}), got "
                         f"{len(constraints)}.")
    spaces = [c.space(s, o, ctx) for s in surfaces]
    defaults = {opt.name: opt.default for opt in CONSTRAINT_OPTIONS}
    cons = []
    for k, (s, sp, con) in enumerate(zip(surfaces, spaces, constraints, strict=True)):
        if not isinstance(con, dict):
            raise TypeError(f"constraints[{k}] must be a dict of design options, got "
                            f"{type(con).__name__}.")
        unknown = sorted(set(con) - set(defaults))
        if unknown:
            raise TypeError(f"constraints[{k}] has unknown key(s) {', '.join(unknown)}; the "
                            f"design's constraints: {', '.join(defaults)}.")
        checked = {opt.name: opt.check(con.get(opt.name, opt.default)) for opt in CONSTRAINT_OPTIONS}
        cons.append(design_constraints(s, sp, checked))
    core_couplings = []
    for item in _sequence(o["couplings"], "couplings"):
        if not (isinstance(item, (tuple, list)) and len(item) == 4):
            raise ValueError("each coupling must be (i, j, correspondence_ij, weight); got "
                             f"{item!r:.80}.")
        i, j, corr, w = item
        i, j = _whole(i, "a coupling's mesh index"), _whole(j, "a coupling's mesh index")
        if not (0 <= i < len(surfaces) and 0 <= j < len(surfaces)) or i == j:
            raise ValueError(f"a coupling joins two different meshes 0..{len(surfaces) - 1}, got "
                             f"({i}, {j}).")
        weight = Option("weight", "float", 1.0, "", minimum=0).check(w)
        p2p = surfaces[i].vertex_map(surfaces[j], corr, name=f"coupling ({i}, {j}) correspondence")
        C = fc.fmap_from_p2p(spaces[i].lb, spaces[j].lb, p2p)  # coefficients on j -> on i
        core_couplings.append((j, i, C, weight))
    coeffs, _ = fc.joint_design(spaces, cons, core_couplings)
    out = []
    for k, (s, sp, x) in enumerate(zip(surfaces, spaces, coeffs, strict=True)):
        r = Result(surface=k)
        r.vectors(o["name"], s.cell_vectors(sp.field(x)))
        c.record_sizes(r, sp)
        out.append(r)
    return out


JOINT_DESIGN = Operation(Spec(
    name="joint_design", label="FVF Joint Design", positional=("constraints", "couplings"),
    summary="Design fields on several meshes at once, coupled by correspondences (paper "
            "Section 5.3, Fig. 12).",
    surfaces=("meshes",),
    options=(
        Option("constraints", "object", None,
               "One dict of design constraints per mesh (directions, zeros, killing, ...)."),
        Option("couplings", "object", (),
               "Sequence of (i, j, correspondence_ij, weight): correspondence_ij maps each point "
               "of mesh i to a point of mesh j; the term is ||D_i C - C D_j||."),
        *c.SPACE_OPTIONS, c.name_option("design", "output cell array on each mesh")),
    outputs=(Output("{name}", "cell", "The designed field on each mesh (active vectors)."),),
    uses_space=True), _joint_design)


def _gradient(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    fv = c.vertex_function(surface, inputs["f"], "f")
    g = dec.gradient(surface.tri, fv)
    if o["rotated"]:
        g = np.cross(dec.face_normals(surface.tri), g)
    name = o["name"] if o["name"] is not None else (
        "rotated_gradient" if o["rotated"] else "gradient")
    res = Result()
    res.vectors(name, surface.cell_vectors(g))
    return res


GRADIENT = Operation(Spec(
    name="gradient", label="FVF Gradient", positional=("f",),
    summary="The surface gradient ∇f of a point scalar (piecewise linear), or N × ∇f.",
    inputs=(Input("f", "point_scalars", "The function (point data)."),),
    options=(Option("rotated", "bool", False,
                    "N x grad f instead (a divergence-free field along the level sets of f)."),
             Option("name", "str", None, "Name of the output cell array (default gradient or "
                                         "rotated_gradient).", optional=True)),
    outputs=(Output("{name}", "cell", "The gradient (pointwise, tangent; active vectors)."),)),
    _gradient)
