"""The operations layer: one implementation of every user-level operation, between the
numerical core (:mod:`fvfviz.core`) and the front ends (PyVista filters, CLI, ParaView plugin,
batch, explorer).

Each operation owns its validation, defaults, method choice, warnings, progress hooks and output
names, and declares them in a :class:`~fvfviz.ops.spec.Spec`; the front ends are thin adapters
(dataset ⇄ :class:`~fvfviz.core.surface.Surface`, call, attach the :class:`Result`) generated
from, or checked against, :data:`OPERATIONS`. numpy/scipy only, like the core, so ParaView's own
Python imports it.

Adding an operation: write its implementation and :class:`Operation` in a module here (or an
existing one of its family) and list it in :data:`OPERATIONS`.

Example
-------
>>> from fvfviz import ops
>>> from fvfviz.core import shapes
>>> from fvfviz.core.surface import surface_from_triangles
>>> import numpy as np
>>> v, f = shapes.icosphere(2)
>>> surface, _ = surface_from_triangles(v, f, np.arange(len(f)), n_cells=len(f))
>>> out = ops.run("akvf", surface, options={"n_fields": 3, "n_functions": 30,
...                                          "n_basis_fields": 30})
>>> sorted(out.cell_data)
['akvf_0', 'akvf_1', 'akvf_2']
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ..core.surface import Surface
from ._common import FACTORIZATION_FIELD, AKVFQualityWarning, BasisSizeWarning
from .analysis import COVARIANT_DERIVATIVE, LIE_BRACKET, SELF_MAP, SINGULARITIES, SYMMETRIZE
from .fields import AKVF, DESIGN, GRADIENT, JOINT_DESIGN
from .flows import FLOW, FlowAccuracyWarning, FlowCostWarning
from .hodge import HODGE
from .spec import Context, Geometry, Input, Operation, Option, Output, Result, Spec
from .topology import TOPOLOGY
from .transport import TRANSPORT, TransportQualityWarning

__all__ = [
    "FACTORIZATION_FIELD",
    "OPERATIONS",
    "AKVFQualityWarning",
    "BasisSizeWarning",
    "Context",
    "FlowAccuracyWarning",
    "FlowCostWarning",
    "Geometry",
    "Input",
    "Operation",
    "Option",
    "Output",
    "Result",
    "Spec",
    "TransportQualityWarning",
    "get",
    "run",
]

#: Every operation by name, in the order the front ends list them.
OPERATIONS: dict[str, Operation] = {op.spec.name: op for op in (
    AKVF, FLOW, LIE_BRACKET, COVARIANT_DERIVATIVE, TRANSPORT, DESIGN, JOINT_DESIGN, SYMMETRIZE,
    SELF_MAP, SINGULARITIES, GRADIENT, HODGE, TOPOLOGY)}


def get(name: str) -> Operation:
    """The operation called ``name`` (or one of its aliases).

    Parameters
    ----------
    name : str
        ``"akvf"``, ``"lie_bracket"`` (alias ``"bracket"``), ...
    """
    if name in OPERATIONS:
        return OPERATIONS[name]
    for op in OPERATIONS.values():
        if name in op.spec.aliases:
            return op
    raise KeyError(f"no operation {name!r}; the operations: {', '.join(OPERATIONS)}.")


def run(name: str, surfaces: Surface | Sequence[Surface], inputs: Mapping[str, Any] | None = None,
        options: Mapping[str, Any] | None = None, context: Context | None = None
        ) -> Result | list[Result]:
    """Run the operation ``name`` (see :class:`Operation`).

    Parameters
    ----------
    name : str
    surfaces : Surface or sequence of Surface
        One per ``spec.surfaces`` (a list of them for ``joint_design``).
    inputs : mapping, optional
        Input arrays by name, in the input's own numbering.
    options : mapping, optional
        Options by name (defaults for the rest).
    context : Context, optional
        Cache and progress (default: a fresh in-memory cache, no progress).
    """
    return get(name)(surfaces, inputs, options, context)
