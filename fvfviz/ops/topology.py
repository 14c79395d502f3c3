"""The topology of a field (critical points by kind, separatrices of the saddles) as an operation;
its result is a new point and line set (:class:`~fvfviz.ops.spec.Geometry`)."""

from __future__ import annotations

import numpy as np

from ..core.surface import Surface
from ..core.topology import END_KINDS, topology
from . import _common as c
from .spec import Context, Geometry, Operation, Option, Output, Result, Spec

__all__ = ["TOPOLOGY"]


def _topology(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    V = c.face_field(surface, inputs["field"], "field")
    t = topology(surface.tri, V, center_tolerance=o["center_tolerance"],
                 with_separatrices=o["separatrices"], step=o["step"],
                 end_radius=o["end_radius"], max_length=o["max_length"])
    cp, sx = t.critical, t.separatrices
    k, p, n_lines = cp.n, sx.points.shape[0], sx.n_lines
    geometry = Geometry(points=np.vstack([cp.points, sx.points]),
                        verts=np.arange(k, dtype=np.int64), line_offsets=sx.offsets.copy(),
                        line_points=k + np.arange(p, dtype=np.int64))
    res = Result(geometry=geometry)

    def on_points(values: np.ndarray, fill: float) -> np.ndarray:
        tail = np.full((p, *values.shape[1:]), fill, dtype=values.dtype)
        return np.concatenate([values, tail])

    def on_lines(values: np.ndarray, fill: float) -> np.ndarray:
        return np.concatenate([np.full(k, fill, dtype=values.dtype), values])

    res.point_data["kind"] = on_points(cp.kind, -1)
    res.point_data["index"] = on_points(cp.index, 0)
    res.point_data["eigenvalues"] = on_points(cp.eigenvalues.real.copy(), 0.0)
    res.point_data["eigenvalues_imag"] = on_points(cp.eigenvalues.imag.copy(), 0.0)
    res.point_data["critical_point"] = on_points(np.arange(k, dtype=np.int64), -1)
    res.active_scalars = "kind"
    res.cell_data["saddle"] = on_lines(sx.saddle, -1)
    res.cell_data["direction"] = on_lines(sx.direction, 0)
    res.cell_data["end_kind"] = on_lines(sx.end_kind, -1)
    res.cell_data["end_point"] = on_lines(sx.end_point, -1)
    res.cell_data["length"] = on_lines(sx.length, 0.0)
    res.field_data["kind_names"] = list(END_KINDS)
    res.field_data["index_total"] = np.array([int(cp.index.sum())])
    res.field_data["kind_counts"] = np.bincount(cp.kind, minlength=6)[:6].astype(np.int64)
    res.field_data["n_separatrices"] = np.array([n_lines])
    return res


TOPOLOGY = Operation(Spec(
    name="topology", label="FVF Topology", positional=("field",), makes_geometry=True,
    summary="The topology of a per-cell field, as a new point and line set: critical points "
            "(source, sink, saddle, center, spiral source or sink; index, the Jacobian's "
            "eigenvalues) and the separatrices of the saddles (exact flow lines).",
    inputs=(c.FIELD,),
    options=(
        Option("center_tolerance", "float", 0.1,
               "A center where |Re λ| <= this times |λ|; a node (real eigenvalues) where "
               "|Im λ| <= this times |λ|; else a spiral.", minimum=0.0),
        Option("separatrices", "bool", True, "Trace the four separatrices of each saddle."),
        Option("step", "float", 1.0, "Distance of a separatrix's seed from its saddle, in mean "
                                     "edge lengths.", minimum=0.0,
               minimum_exclusive=True),
        Option("end_radius", "float", 2.0, "A separatrix ends within this distance of a "
                                           "critical point, in mean edge lengths.", minimum=0.0,
               minimum_exclusive=True),
        Option("max_length", "float", 2.0, "Length bound of a separatrix, in bounding-box "
                                           "diagonals.", minimum=0.0,
               minimum_exclusive=True),
    ),
    outputs=(
        Output("kind", "point", "Kind code of each critical point (a vertex cell each): 0 "
                                "source, 1 sink, 2 saddle, 3 center, 4 spiral source, 5 spiral "
                                "sink (see kind_names); -1 on the separatrices' points."),
        Output("index", "point", "The discrete index of each critical point (+1, -1 saddles)."),
        Output("eigenvalues", "point", "Real parts of the Jacobian's two eigenvalues, shape "
                                       "(n_points, 2), larger first."),
        Output("eigenvalues_imag", "point", "Their imaginary parts (non-zero at centers and "
                                            "spirals)."),
        Output("critical_point", "point", "Id of the critical point (-1 on the lines)."),
        Output("saddle", "cell", "Of each separatrix (a line cell): the critical point it starts "
                                 "from (-1 on the vertex cells)."),
        Output("direction", "cell", "+1: unstable, traced forward; -1: stable, traced backward."),
        Output("end_kind", "cell", "How it ends (see kind_names): the kind of the critical point "
                                   "it reaches, 6 boundary, 7 length bound, 8 stalled."),
        Output("end_point", "cell", "The critical point it ends at (-1: none)."),
        Output("length", "cell", "Its arc length."),
        Output("kind_names", "field", "The names of the kind and end_kind codes."),
        Output("index_total", "field", "Sum of the indices (the Euler characteristic on a closed "
                                       "surface, by Poincaré–Hopf)."),
        Output("kind_counts", "field", "How many critical points of each kind (codes 0-5)."),
        Output("n_separatrices", "field", "How many separatrices."),
    )), _topology)
