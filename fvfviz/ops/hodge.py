"""The Helmholtz–Hodge decomposition of a field, ``V = ∇u + N × ∇v + h``, as an operation."""

from __future__ import annotations

import numpy as np

from ..core import dec
from ..core.hodge import hodge_decomposition
from ..core.surface import Surface
from . import _common as c
from .spec import Context, Operation, Output, Result, Spec

__all__ = ["HODGE"]


def _hodge(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    V = c.face_field(surface, inputs["field"], "field")
    d = hodge_decomposition(surface.tri, V)
    name, res = o["name"], Result()
    res.point_data[f"{name}_u"] = surface.point_values(d.u)
    res.point_data[f"{name}_v"] = surface.point_values(d.v_at_vertices(surface.tri))
    a = dec.face_areas(surface.tri)
    total = float(np.sum(a * np.einsum("ij,ij->i", V, V)))
    shares = []
    for part in ("harmonic", "cogradient", "gradient"):  # the gradient part ends active
        P = getattr(d, part)
        res.vectors(f"{name}_{part}", surface.cell_vectors(P))
        shares.append(float(np.sum(a * np.einsum("ij,ij->i", P, P))) / total if total else 0.0)
    res.field_data[f"{name}_energy"] = np.array(shares[::-1])
    return res


HODGE = Operation(Spec(
    name="hodge", label="FVF Hodge Decomposition", positional=("field",),
    summary="The Helmholtz–Hodge decomposition V = ∇u + N × ∇v + h: gradient, co-gradient and "
            "harmonic parts, L2-orthogonal (Polthier & Preuss 2003).",
    inputs=(c.FIELD,),
    options=(c.name_option("hodge", "outputs' prefix"),),
    outputs=(
        Output("{name}_u", "point", "The potential u (piecewise linear, mean 0)."),
        Output("{name}_v", "point", "The co-potential v, at the points: the mean of its values "
                                    "at the edge midpoints around each (it is a Crouzeix-Raviart "
                                    "function; 0 on the boundary)."),
        Output("{name}_gradient", "cell", "∇u (active vectors)."),
        Output("{name}_cogradient", "cell", "N × ∇v."),
        Output("{name}_harmonic", "cell", "h: divergence- and curl-free (2g dimensions on a "
                                          "closed surface of genus g)."),
        Output("{name}_energy", "field", "Each part's share of the L2 energy (gradient, "
                                         "co-gradient, harmonic; they sum to 1)."),
    )), _hodge)
