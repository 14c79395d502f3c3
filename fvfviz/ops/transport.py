"""Transport of a field to another mesh through a correspondence (paper Lemma 2.4, Fig. 5)."""

from __future__ import annotations

import numpy as np

from .. import core as fc
from ..core.surface import Surface
from . import _common as c
from .spec import Context, Input, Operation, Option, Output, Result, Spec, warn

__all__ = ["TRANSPORT", "TransportQualityWarning"]


class TransportQualityWarning(UserWarning):
    """The correspondence given to a transport tears or collapses the shape (pulled-back
    eigenfunctions oscillate far more than on the target), so the transported field cannot be
    trusted."""


#: The methods: the first three are :func:`fvfviz.core.transport`'s, ``differential`` is
#: :func:`fvfviz.core.differential_transport`.
METHODS = ("pushforward", "potentials", "operator", "differential")


def _transport(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    src, tgt = surfaces
    V = c.face_field(src, inputs["field"], "field")
    p2p = src.vertex_map(tgt, inputs["correspondence"])
    res = Result(surface=1)
    name = o["name"]
    if o["method"] == "differential":
        res.vectors(name, tgt.cell_vectors(fc.differential_transport(src.tri, tgt.tri, V, p2p)))
        return res
    s1, s2 = c.space(src, o, ctx), c.space(tgt, o, ctx)
    out = fc.transport(s1, s2, V, p2p, method=o["method"])
    res.vectors(name, tgt.cell_vectors(out.field))
    q = out.quality
    res.field_data[f"{name}_residual"] = np.array([out.residual])
    res.field_data[f"{name}_map_distortion"] = np.array([q.distortion])
    res.field_data[f"{name}_map_conditioning"] = np.array([q.conditioning])
    res.field_data[f"{name}_map_coverage"] = np.array([q.coverage])
    c.record_sizes(res, s2)
    if q.problem is not None:
        warn(f"{q.problem}; the transported field cannot be trusted. Check the map's direction "
             "(one point of the target per point of the mesh) and its continuity.",
             TransportQualityWarning)
    return res


TRANSPORT = Operation(Spec(
    name="transport", label="FVF Transport", positional=("field",),
    summary="Push a field to another mesh through a correspondence (paper Lemma 2.4, Fig. 5).",
    surfaces=("mesh", "target"),
    inputs=(Input("field", "cell_vectors", "The field on the mesh (cell data; default: the "
                                           "active cell vectors).", required=False),
            Input("correspondence", "point_ids", "For each point of the mesh, the point of the "
                                                 "target it maps to.")),
    options=(
        Option("method", "str", "pushforward",
               "pushforward: dT(V) for any smooth map, Lemma 2.4 as D_V of the map's low-passed "
               "coordinate functions; potentials: the field's Hodge potentials transported as "
               "functions (for near-isometries); operator: the paper's literal fit of the "
               "target's basis operators (ill-posed on real maps); differential: the "
               "piecewise-affine differential of the raw map (the paper's noisier baseline).",
               choices=METHODS),
        Option("n_functions", "int", 200, "N_f on both meshes: the transported potentials live "
                                          "in this many eigenfunctions.", minimum=1,
               label="Number Of Functions"),
        c.N_BASIS_FIELDS, c.BASIS, c.name_option("transported", "output cell array on the target")),
    outputs=(Output("{name}", "cell", "The transported field on the target (active vectors).",
                    surface=1),
             Output("{name}_residual", "field", "Lemma 2.4's relative residual on the "
                                                "low-frequency block.", surface=1),
             Output("{name}_map_distortion", "field", "The map's distortion.", surface=1),
             Output("{name}_map_conditioning", "field", "The map's conditioning.", surface=1),
             Output("{name}_map_coverage", "field", "The share of target vertices reached.",
                    surface=1)),
    uses_space=True), _transport)
