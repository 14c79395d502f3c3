"""The flow of a function along a vector field, ``f ∘ Φ^t`` (Lemma 2.5), with the choice of
method: characteristics (exact flow lines), the spectral exponential, or the hat-basis one."""

from __future__ import annotations

import numpy as np

from .. import core as fc
from ..core._types import FloatArray
from ..core.fvf import spectral_operator
from ..core.surface import Surface
from . import _common as c
from .spec import Context, Input, Operation, Option, Output, Result, Spec, warn

__all__ = ["FLOW", "FLOW_LONG_DIAGONALS", "FLOW_RANGE_TOL", "FlowAccuracyWarning",
           "FlowCostWarning"]


class FlowAccuracyWarning(UserWarning):
    """A flowed function left the range of the initial one (a flow only moves values): the method
    is unstable or inaccurate for this field and time (use ``method="trace"``)."""


class FlowCostWarning(UserWarning):
    """A flow time so long that the fastest points travel many times across the mesh (``t`` is
    in the field's own units, so this is usually a time meant for another scale): the trace's
    cost and the flow lines' error both grow with the distance travelled."""


#: A flow whose fastest points travel more than this many bounding-box diagonals warns before
#: it starts (a unit-L2 field is fast on a small mesh: the README's t = 1.5 on a 48k-vertex
#: horse of diagonal 0.25 meant about 250 diagonals). Such a flow is no longer slow (the trace
#: composes steps of its vertex map: linear in the distance, a few located points per vertex
#: and diagonal), but the flow lines of the piecewise-constant field drift from the smooth ones
#: by an error that grows with the distance (the rotation of a 2.5k-vertex sphere: 1.2% after
#: one diagonal, 5% after 16, 19% after 64), so so long a time is usually a mistake of units.
FLOW_LONG_DIAGONALS = 10.0

#: Overshoot of ``[min f, max f]``, as a fraction of its width, above which a flow warns.
FLOW_RANGE_TOL = 0.05
#: ``auto`` keeps the spectral result only if it overshoots the range by at most this much.
AUTO_SPECTRAL_TOL = 0.01

METHODS = ("auto", "trace", "spectral", "hat")


def _flow(surfaces: list[Surface], inputs: dict, o: dict, ctx: Context) -> Result:
    (surface,) = surfaces
    scalar = np.ndim(o["t"]) == 0
    ts: FloatArray = np.atleast_1d(np.asarray(o["t"], dtype=np.float64))
    f0 = c.vertex_function(surface, inputs["f"], "f")
    V = c.face_field(surface, inputs["field"], "field")
    method = o["method"]
    vmax = float(np.abs(V).max())
    if vmax == 0.0:  # the zero field's flow is the identity, whatever the method
        vals = np.repeat(f0[None, :], ts.size, axis=0)
        method = "identity"
    else:
        # the flow of V for time t is the flow of V / s for time s t: work with a field of unit
        # largest component (a field x 1e300 overflowed to NaN)
        with np.errstate(over="ignore"):
            V, times = V / vmax, ts * vmax
        if not np.isfinite(times).all():
            raise ValueError(f"t times the field's size overflows ({float(np.abs(ts).max()):.3g} "
                             f"x {vmax:.3g}); rescale the field or the time.")
        _check_travel(surface, vmax_speed(V) * vmax, float(np.abs(ts).max()), method)
        vals, method = _flow_values(surface, V, f0, times, method, o["n_functions"], ctx)
    res = Result()
    name = o["name"]
    if scalar:
        res.point_data[name] = surface.point_values(vals[0])
        res.active_scalars = name
    else:
        for k in range(ts.size):
            res.point_data[f"{name}_{k}"] = surface.point_values(vals[k])
        res.field_data[f"{name}_times"] = ts
        res.active_scalars = f"{name}_0"
    res.field_data[f"{name}_method"] = [method]
    return res


def vmax_speed(V: FloatArray) -> float:
    """The largest speed ``max_r |V_r|`` of a per-face field."""
    return float(np.sqrt(np.einsum("ij,ij->i", V, V).max()))


def _check_travel(surface: Surface, speed: float, t: float, method: str) -> None:
    """Warn before a flow whose fastest points would cross the mesh many times (``speed`` and
    ``t`` of the same field: their product is a distance)."""
    v = surface.tri.vertices
    diagonal = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    travel = t * speed / diagonal
    if method in ("auto", "trace") and travel > FLOW_LONG_DIAGONALS:
        warn(f"t = {t:.3g} moves the fastest points about {travel:.0f} times the mesh's diagonal "
             f"({diagonal:.3g}): t is in the field's own units (a field of speed s moves a point "
             f"by s·t), and this field is fast here. The trace's cost grows linearly with that "
             f"distance, and so does the error of its flow lines (those of the per-face field "
             f"drift from the smooth ones). For one diagonal at the top speed, t = "
             f"{t / travel:.3g}; for a Killing field, method='spectral' costs the same for any "
             "t.", FlowCostWarning)


def _flow_values(surface: Surface, V: FloatArray, f0: FloatArray, times: FloatArray,
                 method: str, n_functions: int, ctx: Context) -> tuple[FloatArray, str]:
    """The flowed values ``(len(times), n)`` and the method that gave them."""
    lo, hi = float(f0.min()), float(f0.max())
    width = max(hi - lo, np.finfo(float).tiny)

    def overshoot(v: FloatArray) -> float:
        return float(np.max(np.maximum(v - hi, lo - v))) / width if np.isfinite(v).all() else np.inf

    if method == "auto":
        lb = c.lb_basis(surface, n_functions, ctx)
        D = spectral_operator(surface.tri, lb, V)
        if fc.commutator_residual(lb, D) <= c.AKVF_RESIDUAL_WARN:
            candidate = fc.flow(lb, D, f0, times)
            if overshoot(candidate) <= AUTO_SPECTRAL_TOL:
                return candidate, "spectral"
        method = "trace"
    if method == "trace":
        vals, unfinished = fc.flow_trace(surface.tri, V, f0, times)
        if unfinished:
            warn(f"{unfinished} flow lines hit the bound on face crossings before their time was "
                 "used up (a very long time for this field); their values are where they "
                 "stopped.", FlowAccuracyWarning)
        return vals, method
    if method == "spectral":
        lb = c.lb_basis(surface, n_functions, ctx)
        vals = fc.flow(lb, spectral_operator(surface.tri, lb, V), f0, times)
    else:
        vals = fc.flow_hat(surface.tri, V, f0, times)
    over = overshoot(vals)
    if over > FLOW_RANGE_TOL:
        warn(f"the {method} flow leaves the range of f by {over:.3g} of its width (a flow only "
             f"moves values); method='{method}' is not accurate for this field and time, use "
             "method='trace'.", FlowAccuracyWarning)
    return vals, method


FLOW = Operation(Spec(
    name="flow", label="FVF Flow", positional=("f", "t"),
    summary="Flow a function along a vector field: f ∘ Φᵗ (Lemma 2.5), by exact flow lines or "
            "the spectral exponential.",
    inputs=(Input("f", "point_scalars", "The function to flow (point data)."),
            Input("field", "cell_vectors", "The field to flow along (cell data; default: the "
                                           "active cell vectors).", required=False)),
    options=(
        Option("t", "floats", None,
               "Flow time(s), in the field's own units: a field of speed s moves a point by "
               "s*t along its flow line; negative times flow backwards.", label="Time"),
        Option("method", "str", "auto",
               "trace: every point follows its exact flow line (stable, values stay in range); "
               "spectral: exp(t D_V) f in the LB basis (exact for Killing fields resolved by the "
               "basis); hat: the sparse hat-basis exponential (unstable on real meshes); auto: "
               "spectral when the field is approximately Killing and the result stays in range, "
               "else trace.", choices=METHODS),
        c.N_FUNCTIONS,
        c.name_option("fvf_flow", "output point array (name_0, name_1, ... for several times)"),
    ),
    outputs=(Output("{name}", "point", "f o Phi^t (one array per time: name_k, with the field "
                                       "data name_times)."),
             Output("{name}_method", "field", "The method used.")),
    ), _flow)
