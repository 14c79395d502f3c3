"""Operations that analyse fields and functions: Lie bracket, covariant derivative,
symmetrization of a function, a symmetry as a self-map, singular points."""

from __future__ import annotations

import math

import numpy as np

from .. import core as fc
from ..core.fvf import spectral_operator
from ..core.singularities import singularities as core_singularities
from ..core.surface import Surface
from . import _common as c
from .spec import Context, Input, Operation, Option, Output, Result, Spec, attributed_warnings

__all__ = ["COVARIANT_DERIVATIVE", "LIE_BRACKET", "SELF_MAP", "SINGULARITIES", "SYMMETRIZE"]

_A = Input("a", "cell_vectors", "The field V_a (cell data).")
_B = Input("b", "cell_vectors", "The field V_b (cell data).", surface=0)


def _pair(surface: Surface, inputs: dict, o: dict, ctx: Context
          ) -> tuple[fc.FVFSpace, np.ndarray, np.ndarray]:
    """The space, and both fields projected on its N_D basis fields."""
    Va, Vb = (c.face_field(surface, inputs[k], k) for k in ("a", "b"))
    space = c.space(surface, o, ctx)
    return space, space.coefficients(Va), space.coefficients(Vb)


def _lie_bracket(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    space, a, b = _pair(surface, inputs, o, ctx)
    coeffs, resid = fc.lie_bracket(space, a, b)
    res = Result()
    res.vectors(o["name"], surface.cell_vectors(space.field(coeffs)))
    res.field_data[f"{o['name']}_residual"] = np.array([resid])
    c.record_sizes(res, space)
    return res


LIE_BRACKET = Operation(Spec(
    name="lie_bracket", label="FVF Lie Bracket", aliases=("bracket",), positional=("a", "b"),
    summary="The Lie bracket [V_a, V_b] from D_a D_b − D_b D_a (paper Eq. 5); both fields are "
            "first projected on the N_D basis fields.",
    inputs=(_A, _B),
    options=(*c.SPACE_OPTIONS, c.name_option("lie_bracket", "output cell array")),
    outputs=(Output("{name}", "cell", "The bracket (active vectors)."),
             Output("{name}_residual", "field", "How far the commutator is from a vector "
                                                "field's operator.")),
    uses_space=True), _lie_bracket)


def _covariant(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    space, a, b = _pair(surface, inputs, o, ctx)
    res = Result()
    res.vectors(o["name"], surface.cell_vectors(space.field(fc.covariant_derivative(space, a, b))))
    c.record_sizes(res, space)
    return res


COVARIANT_DERIVATIVE = Operation(Spec(
    name="covariant_derivative", label="FVF Covariant Derivative", aliases=("covariant",),
    positional=("a", "b"),
    summary="The covariant derivative ∇_{V_a} V_b through the Koszul formula (paper Eq. 7).",
    inputs=(Input("a", "cell_vectors", "The direction V_a of differentiation (cell data)."),
            Input("b", "cell_vectors", "The field V_b that is differentiated (cell data).")),
    options=(*c.SPACE_OPTIONS, c.name_option("covariant_derivative", "output cell array")),
    outputs=(Output("{name}", "cell", "The covariant derivative (active vectors)."),),
    uses_space=True), _covariant)


def _symmetrize(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    f = c.vertex_function(surface, inputs["f"], "f")
    V = c.face_field(surface, inputs["field"], "field")
    lb = c.lb_basis(surface, o["n_functions"], ctx)
    vals, k = fc.symmetrize(lb, spectral_operator(surface.tri, lb, V), f, tol=o["tol"])
    res = Result()
    res.point_data[o["name"]] = surface.point_values(vals)
    res.active_scalars = o["name"]
    res.field_data[f"{o['name']}_kernel_dim"] = np.array([k])
    return res


SYMMETRIZE = Operation(Spec(
    name="symmetrize", label="FVF Symmetrize", positional=("f",),
    summary="Symmetrize a function: project it on the numerical kernel of D_V, the part that the "
            "field's flow leaves unchanged (paper Section 5.2, Fig. 10).",
    inputs=(Input("f", "point_scalars", "The function (point data)."),
            Input("field", "cell_vectors", "The field V, e.g. an AKVF (cell data; default: the "
                                           "active cell vectors).", required=False)),
    options=(Option("tol", "float", 0.02, "Singular values of D_V below tol times the largest "
                                          "span the kernel.", minimum=0, minimum_exclusive=True,
                    maximum=1, label="Kernel Tolerance"),
             c.N_FUNCTIONS, c.name_option("symmetrized", "output point array")),
    outputs=(Output("{name}", "point", "The symmetrized function."),
             Output("{name}_kernel_dim", "field", "Dimension of the kernel used.")),
    ), _symmetrize)


def _self_map(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    if (o["reflection_normal"] is None) == (o["rotation_axis"] is None):
        raise ValueError("give exactly one of reflection_normal (a mirror plane's normal) and "
                         "rotation_axis (with angle).")
    sm = fc.self_map(surface.tri, c.lb_basis(surface, o["n_functions"], ctx),
                     reflection_normal=o["reflection_normal"], rotation_axis=o["rotation_axis"],
                     angle=o["angle"], center=o["center"])
    res = Result()
    res.point_data[o["name"]] = surface.point_values(surface.vertex_to_point[sm.p2p], fill=-1)
    res.field_data[f"{o['name']}_mean_distance"] = np.array([sm.mean_distance])
    res.field_data[f"{o['name']}_orthogonality_error"] = np.array([sm.orthogonality_error])
    return res


SELF_MAP = Operation(Spec(
    name="self_map", label="FVF Self Map", aliases=("self-map",),
    summary="A user-given reflection or rotation as a point map, with its quality.",
    options=(
        Option("reflection_normal", "vector3", None, "Normal of the mirror plane (through "
                                                     "center).", optional=True),
        Option("rotation_axis", "vector3", None, "Axis of the rotation (through center); give "
                                                 "exactly one of the two.", optional=True),
        Option("angle", "float", math.pi, "Rotation angle in radians."),
        Option("center", "vector3", None, "A point of the plane or axis (default: the "
                                          "area-weighted centroid).", optional=True),
        c.N_FUNCTIONS, c.name_option("self_map", "output point array")),
    outputs=(Output("{name}", "point", "The matched point of each point's image (-1 for unused "
                                       "points)."),
             Output("{name}_mean_distance", "field", "Mean distance to the matched points, in "
                                                     "mean edge lengths."),
             Output("{name}_orthogonality_error", "field", "Of its N_f x N_f functional map.")),
    ), _self_map)


def _singularities(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    V = c.face_field(surface, inputs["field"], "field")
    with attributed_warnings():
        s = core_singularities(surface.tri, V)
    res = Result()
    res.point_data[o["name"]] = surface.point_values(s.index, fill=0)
    defined = s.interior if s.defined is None else s.interior & s.defined
    res.point_data[f"{o['name']}_defined"] = surface.point_values(defined.astype(np.uint8),
                                                                  fill=0)
    res.active_scalars = o["name"]
    res.field_data[f"{o['name']}_total"] = np.array([s.total])
    res.field_data[f"{o['name']}_points"] = surface.vertex_to_point[s.vertices]
    return res


SINGULARITIES = Operation(Spec(
    name="singularities", label="FVF Singularities", positional=("field",),
    summary="Singular points of a per-cell field and their indices (the field's turn around "
            "each vertex's one-ring, corrected by the angle defect).",
    inputs=(c.FIELD,),
    options=(c.name_option("singularity_index", "output point array"),),
    outputs=(Output("{name}", "point", "Index at each point: +1 sources, sinks, vortices; -1 "
                                       "saddles; 0 elsewhere and on the boundary."),
             Output("{name}_defined", "point", "1 where the index is defined: an interior "
                                               "point whose faces all have a direction (0 on "
                                               "the boundary and where the field vanishes)."),
             Output("{name}_total", "field", "Sum of the indices (the Euler characteristic on a "
                                             "closed surface)."),
             Output("{name}_points", "field", "Ids of the singular points.")),
    ), _singularities)
