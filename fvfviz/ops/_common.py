"""What several operations share: the basis options, the checked sizes, the cached bases, the
input arrays made into core arrays, and the warnings that say a result is doubtful."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import core as fc
from ..core._types import FloatArray
from ..core.field_basis import BASES
from ..core.fvf import as_face_field
from ..core.lb_basis import LBBasis
from ..core.surface import Surface
from .spec import Context, Input, Option, Result, attributed_warnings, warn

__all__ = [
    "AKVF_RESIDUAL_WARN",
    "BASIS",
    "FACTORIZATION_FIELD",
    "FIELD",
    "N_BASIS_FIELDS",
    "N_FUNCTIONS",
    "AKVFQualityWarning",
    "BasisSizeWarning",
    "face_field",
    "lb_basis",
    "name_option",
    "record_sizes",
    "space",
    "vertex_function",
]

#: Relative commutator residual of the first AKVF above which the result is flagged. Measured at
#: N_f = N_D = 100: surfaces of revolution and spheres 0.002-0.009 (teapot's body 0.009), shapes
#: without a continuous symmetry 0.12-0.17 (homer, fandisk, spot, bunny, cat, camel, lion, cow).
AKVF_RESIDUAL_WARN = 0.05

N_FUNCTIONS = Option("n_functions", "int", 100,
                     "How many Laplace-Beltrami eigenfunctions the operators act on (N_f).",
                     minimum=1, label="Number Of Functions")
N_BASIS_FIELDS = Option("n_basis_fields", "int", 100,
                        "How many basis vector fields represent a field (the paper's N_D).",
                        minimum=1, label="Number Of Basis Fields")
BASIS = Option("basis", "str", "gradient",
               "Vector-field basis: gradient (gradients and rotated gradients of LB "
               "eigenfunctions plus harmonic fields; fast) or hodge (1-form Hodge eigenfields, "
               "the paper's).", choices=BASES, label="Vector Field Basis")
SPACE_OPTIONS = (N_FUNCTIONS, N_BASIS_FIELDS, BASIS)
#: The field an analysis reads (singularities, Hodge parts, topology).
FIELD = Input("field", "cell_vectors", "The field (cell data; default: the active cell vectors).",
              required=False)


def name_option(default: str, what: str = "output array") -> Option:
    """The ``name`` option: the name of the operation's main output array."""
    return Option("name", "str", default, f"Name of the {what}.", label="Output Array Name")


class AKVFQualityWarning(UserWarning):
    """The best approximately Killing field is far from Killing: the shape has no near-symmetry
    (or the basis is too small)."""


class BasisSizeWarning(UserWarning):
    """A requested basis size was more than the mesh supports and was lowered."""


def sizes(surface: Surface, n_functions: int, n_basis_fields: int | None = None,
          basis: str = "gradient") -> tuple[int, int]:
    """``(N_f, N_D)`` lowered to what the mesh supports, with a :class:`BasisSizeWarning` when
    they were lowered (``N_D`` is 0 when ``n_basis_fields`` is None)."""
    tri = surface.tri
    nf = min(n_functions, tri.n_vertices)
    if nf < n_functions:
        warn(f"n_functions={n_functions} is more than the mesh's {tri.n_vertices} vertices; "
             f"using {nf} (a function basis cannot be larger than the vertex count).",
             BasisSizeWarning)
    if n_basis_fields is None:
        return nf, 0
    most = fc.max_basis_fields(tri, basis)
    nd = min(n_basis_fields, most)
    if nd < n_basis_fields:
        warn(f"n_basis_fields={n_basis_fields} is more than the {most} fields a {basis} basis "
             f"has on this mesh; using {nd}.", BasisSizeWarning)
    return nf, nd


def space(surface: Surface, options: dict[str, Any], context: Context) -> fc.FVFSpace:
    """The FVF space of the operation's ``n_functions``, ``n_basis_fields`` and ``basis``, from
    the context's cache, with its progress callbacks."""
    nf, nd = sizes(surface, options["n_functions"], options["n_basis_fields"], options["basis"])
    return context.cache.get(surface.tri, n_functions=nf, n_basis_fields=nd,
                             basis=options["basis"], **context.progress)


def lb_basis(surface: Surface, n_functions: int, context: Context) -> LBBasis:
    """The cached LB eigenbasis, for operations that need no vector-field basis."""
    nf, _ = sizes(surface, n_functions)
    progress = {k: v for k, v in context.progress.items() if k in ("progress", "eigen_progress")}
    return context.cache.lb(surface.tri, nf, **progress)


def face_field(surface: Surface, values: Any, name: str) -> FloatArray:
    """Input cell vectors ``(n_cells, 3)`` → the core's per-face tangent field ``(m, 3)``
    (a :class:`~fvfviz.core.NonTangentFieldWarning` when the normal part is large)."""
    if values is None:
        raise TypeError(f"no {name} given: pass the cell vectors (n_cells, 3) as the input "
                        f"{name!r}.")
    v = _numeric(values, name)
    if v.shape != (surface.n_cells, 3):
        hint = (" It looks like point data: vector fields are cell data (average it to cells "
                "first, e.g. PyVista's point_data_to_cell_data()).") if v.shape == (
            surface.n_points, 3) else ""
        raise ValueError(f"{name} must be cell vectors of shape (n_cells, 3) = "
                         f"({surface.n_cells}, 3), got {v.shape}.{hint}")
    with attributed_warnings():
        return as_face_field(surface.tri, surface.face_vectors(v), name=name)


def vertex_function(surface: Surface, values: Any, name: str) -> FloatArray:
    """Input point values ``(n_points,)`` → values at the core's vertices ``(n,)``."""
    f = _numeric(values, name)
    if f.shape != (surface.n_points,):
        raise ValueError(f"{name} must be a point scalar of shape (n_points,) = "
                         f"({surface.n_points},), got {f.shape}; pick a scalar array (or one "
                         "component).")
    fv = surface.vertex_values(f)
    if not np.isfinite(fv).all():
        raise ValueError(f"{name} has NaN or inf values at {int((~np.isfinite(fv)).sum())} "
                         "points of the surface.")
    return fv


def _numeric(values: Any, name: str) -> FloatArray:
    arr = np.asarray(values)
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number)
                                   or np.issubdtype(arr.dtype, np.bool_)):
        raise TypeError(f"{name} must be a numeric array, got dtype {arr.dtype}.")
    return arr.astype(np.float64)


#: The field data naming the factorization the space's eigen-solve ran on (one string, see
#: :data:`fvfviz.core.space.FACTORIZATIONS`).
FACTORIZATION_FIELD = "fvf_factorization_backend"


def record_sizes(result: Result, space_: fc.FVFSpace) -> None:
    """The sizes used, in the field data ``fvf_n_functions`` and ``fvf_n_basis_fields``, and
    the factorization behind the space's eigenbasis in ``fvf_factorization_backend``
    (``"cholmod"``, ``"superlu"``: the slow fallback without ``cholespy``, ``"dense"``,
    ``"cache"``: read from the cache directory, or ``"unknown"``)."""
    result.field_data["fvf_n_functions"] = np.array([space_.n_functions])
    result.field_data["fvf_n_basis_fields"] = np.array([space_.n_basis_fields])
    result.field_data[FACTORIZATION_FIELD] = [space_.factorization]
