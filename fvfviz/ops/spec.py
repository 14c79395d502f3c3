"""Declared specifications of the user-level operations, and the objects they exchange.

An operation is a function ``impl(surfaces, inputs, options, context) -> Result`` together with
its :class:`Spec`: its name, the data it reads from the dataset (:class:`Input`), its options
(:class:`Option`: type, default, choices, bounds and one line of help) and the arrays it writes
(:class:`Output`). Every front end (PyVista filters, CLI, ParaView plugin, batch, explorer) is
generated from, or checked against, these specs; the checks of an option are written once, in
:meth:`Option.check`, and run by :meth:`Operation.__call__` whatever the front end.

numpy only (no pyvista, no vtk), so ParaView's own Python imports it.
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from ..core._types import FloatArray
from ..core.cache import SpaceCache
from ..core.surface import Surface

__all__ = ["Context", "Geometry", "Input", "Operation", "Option", "Output", "Result", "Spec",
           "warn"]

#: Option kinds: scalars, ``floats`` (a number or a non-empty sequence of numbers),
#: ``vector3`` (three finite numbers) and ``object`` (structured, checked by the operation).
OptionKind = Literal["int", "float", "bool", "str", "floats", "vector3", "object"]


@dataclass(frozen=True)
class Option:
    """One option of an operation.

    Attributes
    ----------
    name : str
        Keyword name (``n_functions``); the CLI flag is ``--n-functions``, the ParaView property
        ``NumberOfFunctions`` (see :attr:`label`).
    kind : {"int", "float", "bool", "str", "floats", "vector3", "object"}
        ``floats``: a number stays a float, a sequence becomes a float array.
    default : object
        ``None`` with ``optional=True`` means "not given" (the operation picks).
    help : str
        One line, shown by every front end.
    choices : tuple of str, optional
    minimum, maximum : float, optional
        Inclusive bounds (``minimum_exclusive`` makes the lower one strict).
    optional : bool
        ``None`` is accepted.
    label : str, optional
        Title-case name for GUIs (default from ``name``).
    """

    name: str
    kind: OptionKind
    default: Any
    help: str
    choices: tuple[str, ...] | None = None
    minimum: float | None = None
    maximum: float | None = None
    minimum_exclusive: bool = False
    optional: bool = False
    label: str | None = None

    @property
    def title(self) -> str:
        """GUI label: ``label`` or the name in title case."""
        return self.label or self.name.replace("_", " ").title()

    def check(self, value: Any) -> Any:
        """The validated value (ints as ``int``, floats as ``float``, ``floats`` as a float
        array, ``vector3`` as a float array of shape (3,)).

        Raises
        ------
        TypeError
            Wrong type (a bool for a number, a float for an int, a string for a number, ...).
        ValueError
            Out of bounds, not one of the choices, not finite.
        """
        if value is None:
            if self.optional or self.kind == "object":
                return None
            raise TypeError(f"{self.name} must not be None.")
        k = self.kind
        if k == "object":
            return value
        if k == "bool":
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"{self.name} must be a bool (True or False), got "
                                f"{type(value).__name__} {value!r}.")
            return bool(value)
        if k == "str":
            if not isinstance(value, str):
                raise TypeError(f"{self.name} must be a string, got {type(value).__name__}.")
            if self.choices is not None and value not in self.choices:
                *first, last = map(repr, self.choices)
                either = f"{', '.join(first)} or {last}" if first else last
                raise ValueError(f"{self.name} must be {either}, got {value!r}.")
            if not value:
                raise ValueError(f"{self.name} must not be empty.")
            return value
        if k == "int":
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"{self.name} must be an int, got {type(value).__name__} {value!r}.")
            return self._bounded(int(value))
        if k == "float":
            return self._bounded(self._number(value, self.name))
        if k == "vector3":
            items = value.tolist() if isinstance(value, np.ndarray) else value
            if not isinstance(items, (list, tuple)) or len(items) != 3:
                raise ValueError(f"{self.name} must be three numbers (x, y, z), got {value!r}.")
            return np.array([self._number(x, self.name) for x in items])
        # floats: a number (kept a float) or a non-empty sequence of numbers (a float array)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if not isinstance(value, (list, tuple)):
            return self._bounded(self._number(value, self.name))
        items = list(value)
        if not items:
            raise ValueError(f"{self.name} must be a number or a non-empty sequence of numbers.")
        return np.array([self._bounded(self._number(x, self.name)) for x in items])

    @staticmethod
    def _number(value: Any, name: str) -> float:
        if isinstance(value, np.ndarray) and value.ndim == 0:
            value = value[()]
        if isinstance(value, (bool, np.bool_)) or not isinstance(
                value, (int, float, np.integer, np.floating)):
            raise TypeError(f"{name} must be a real number, got {type(value).__name__} {value!r}.")
        x = float(value)
        if not math.isfinite(x):
            raise ValueError(f"{name} must be finite, got {value!r}.")
        return x

    def _bounded(self, x: Any) -> Any:
        lo, hi = self.minimum, self.maximum
        if lo is not None and (x <= lo if self.minimum_exclusive else x < lo):
            raise ValueError(f"{self.name} must be {'>' if self.minimum_exclusive else '>='} "
                             f"{lo:g}, got {x!r}.")
        if hi is not None and x > hi:
            raise ValueError(f"{self.name} must be <= {hi:g}, got {x!r}.")
        return x


@dataclass(frozen=True)
class Input:
    """Data an operation reads from its dataset.

    Attributes
    ----------
    name : str
        Keyword name (``field``, ``f``, ``a``).
    kind : {"cell_vectors", "point_scalars", "point_ids"}
        A tangent field (cell data, shape (n_cells, 3)), a function (point data, (n_points,)) or
        point ids (point data of ints, e.g. a correspondence into a second surface).
    help : str
    required : bool
        False: a field defaults to the dataset's active cell vectors (the front end resolves it).
    surface : int
        Which input surface it lives on (0: the input, 1: the second input).
    """

    name: str
    kind: Literal["cell_vectors", "point_scalars", "point_ids"]
    help: str
    required: bool = True
    surface: int = 0


@dataclass(frozen=True)
class Output:
    """An array an operation writes. ``name`` may hold ``{name}`` (the ``name`` option) and
    ``{k}`` (a running index: ``akvf_{k}``)."""

    name: str
    where: Literal["point", "cell", "field"]
    help: str
    surface: int = 0


@dataclass(frozen=True)
class Spec:
    """What an operation is, for every front end.

    Attributes
    ----------
    name : str
        ``akvf``: the filter ``fvf_akvf``, the function ``fvfviz.akvf``, the CLI command
        ``fvfviz akvf``, the batch step ``akvf``, the ParaView filter ``FVF AKVF``.
    summary : str
        One sentence (help, tooltips, the README's table).
    inputs, options, outputs : tuple
    surfaces : tuple of str
        Names of the surfaces it takes (``("mesh",)``, ``("mesh", "target")``).
    uses_space : bool
        It builds the FVF space (N_f, N_D, basis, cache and progress apply).
    aliases : tuple of str
        Older CLI verbs kept working.
    label : str
        The ParaView filter's label.
    positional : tuple of str
        Inputs and options the Python function takes positionally after its surfaces, in order
        (``("f", "t")`` for ``flow(mesh, f, t)``); the rest are keyword-only.
    makes_geometry : bool
        Its result is a new point and line set (:class:`Geometry`), not arrays on the input.
    """

    name: str
    summary: str
    inputs: tuple[Input, ...] = ()
    options: tuple[Option, ...] = ()
    outputs: tuple[Output, ...] = ()
    surfaces: tuple[str, ...] = ("mesh",)
    uses_space: bool = False
    aliases: tuple[str, ...] = ()
    label: str = ""
    positional: tuple[str, ...] = ()
    makes_geometry: bool = False

    def option(self, name: str) -> Option:
        """The option called ``name`` (KeyError naming the options otherwise)."""
        for o in self.options:
            if o.name == name:
                return o
        raise KeyError(f"{self.name} has no option {name!r}; its options: "
                       f"{', '.join(o.name for o in self.options)}.")

    @property
    def defaults(self) -> dict[str, Any]:
        return {o.name: o.default for o in self.options}

    def check_options(self, options: Mapping[str, Any]) -> dict[str, Any]:
        """Every option validated (defaults for those not given); unknown names are a TypeError
        that lists the known ones."""
        known = {o.name for o in self.options}
        unknown = sorted(set(options) - known)
        if unknown:
            raise TypeError(f"{self.name} got unknown option(s) {', '.join(unknown)}; its options: "
                            f"{', '.join(o.name for o in self.options)}.")
        return {o.name: o.check(options.get(o.name, o.default)) for o in self.options}


@dataclass(frozen=True)
class Geometry:
    """A new point and line set an operation makes (critical points, separatrices), instead of
    arrays on its input: the front ends build a new dataset (a PolyData) from it.

    Attributes
    ----------
    points : ndarray, shape (k, 3)
    verts : ndarray of int, shape (v,)
        One vertex cell per entry (a point id).
    line_offsets : ndarray of int, shape (n_lines + 1,)
        Line ``j`` is the points ``line_points[line_offsets[j]:line_offsets[j + 1]]``.
    line_points : ndarray of int, shape (p,)
        Point ids of the lines, in order.

    The cells are numbered as VTK's PolyData does: the vertex cells first, then the lines.
    """

    points: FloatArray
    verts: Any = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    line_offsets: Any = field(default_factory=lambda: np.zeros(1, dtype=np.int64))
    line_points: Any = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def n_points(self) -> int:
        return int(np.asarray(self.points).shape[0])

    @property
    def n_cells(self) -> int:
        return int(np.asarray(self.verts).size + np.asarray(self.line_offsets).size - 1)


@dataclass
class Result:
    """What an operation gives back, in the numbering of the input's own points and cells, or
    a new dataset (:attr:`geometry`).

    Attributes
    ----------
    point_data, cell_data : dict of str to ndarray
        Pointwise arrays, shape (n_points, ...) / (n_cells, ...) of the surface they belong to
        (or of :attr:`geometry`'s points and cells).
    field_data : dict of str to ndarray or list of str
    active_vectors, active_scalars : str, optional
        The names to make active.
    surface : int
        Which of the operation's surfaces it belongs to (1: the target of a transport).
    geometry : Geometry, optional
        A new point and line set: the front ends return a new dataset of it, with the arrays
        above on its points and cells, instead of the input with them.
    """

    point_data: dict[str, Any] = field(default_factory=dict)
    cell_data: dict[str, Any] = field(default_factory=dict)
    field_data: dict[str, Any] = field(default_factory=dict)
    active_vectors: str | None = None
    active_scalars: str | None = None
    surface: int = 0
    geometry: Geometry | None = None

    def vectors(self, name: str, values: FloatArray) -> None:
        """Add the cell vectors ``name`` and make them active."""
        self.cell_data[name] = values
        self.active_vectors = name


@dataclass
class Context:
    """How an operation runs: where its bases are cached and where progress goes.

    Attributes
    ----------
    cache : SpaceCache
    progress : dict
        Callbacks for :meth:`SpaceCache.get` (``progress``, ``eigen_progress``,
        ``basis_progress``, ``chunk_progress``); empty for none.
    """

    cache: SpaceCache = field(default_factory=SpaceCache)
    progress: dict[str, Any] = field(default_factory=dict)


Impl = Callable[..., "Result | list[Result]"]


@dataclass(frozen=True)
class Operation:
    """An operation: its :class:`Spec` and implementation. Calling it validates every option
    against the spec, then runs it.

    ``op(surfaces, inputs, options, context)``: ``surfaces`` one :class:`Surface` per
    ``spec.surfaces`` (or a sequence of them for joint design), ``inputs`` arrays by input name
    (in the input's own numbering; None for an optional one not given), ``options`` by name.
    """

    spec: Spec
    impl: Impl

    def __call__(self, surfaces: Surface | Sequence[Surface], inputs: Mapping[str, Any] | None = None,
                 options: Mapping[str, Any] | None = None, context: Context | None = None
                 ) -> Result | list[Result]:
        surfs = [surfaces] if isinstance(surfaces, Surface) else list(surfaces)
        if self.spec.surfaces != ("meshes",) and len(surfs) != len(self.spec.surfaces):
            raise TypeError(f"{self.spec.name} takes {len(self.spec.surfaces)} surface(s) "
                            f"({', '.join(self.spec.surfaces)}), got {len(surfs)}.")
        if not all(isinstance(s, Surface) for s in surfs):
            raise TypeError(f"{self.spec.name} takes fvfviz.core.surface.Surface objects (see "
                            "surface_from_triangles), got "
                            f"{', '.join(sorted({type(s).__name__ for s in surfs}))}.")
        given = dict(inputs or {})
        for inp in self.spec.inputs:
            if inp.required and given.get(inp.name) is None:
                raise TypeError(f"{self.spec.name} needs the input {inp.name!r} ({inp.help}).")
        unknown = sorted(set(given) - {i.name for i in self.spec.inputs})
        if unknown:
            raise TypeError(f"{self.spec.name} got unknown input(s) {', '.join(unknown)}.")
        opts = self.spec.check_options(dict(options or {}))
        given = {i.name: given.get(i.name) for i in self.spec.inputs}  # None: not given
        result = self.impl(surfs, given, opts, context or Context())
        for r in result if isinstance(result, list) else [result]:
            if (r.geometry is not None) != self.spec.makes_geometry:
                raise RuntimeError(f"{self.spec.name}: its result does not match its spec "
                                   "(makes_geometry); please report this.")
        return result


def _ours(module: str) -> bool:
    """A module of the fvfviz package (not the plugin module ``fvfviz_paraview``)."""
    return module == "fvfviz" or module.startswith("fvfviz.")


class attributed_warnings:
    """The warnings raised inside (by the core, with its own stack levels) re-issued by
    :func:`warn` when the block ends: attributed to the user's line, under the caller's filters.
    A class, not a generator, so that no frame of ``contextlib`` stands between the block and
    :func:`warn`'s walk up the stack."""

    def __enter__(self) -> None:
        self._catcher = warnings.catch_warnings(record=True)
        self._caught = self._catcher.__enter__()
        warnings.simplefilter("always")

    def __exit__(self, *exc: Any) -> None:
        self._catcher.__exit__(*exc)
        for w in self._caught or ():
            warn(str(w.message), w.category)


def warn(message: str, category: type[Warning]) -> None:
    """``warnings.warn`` attributed to the first caller outside fvfviz (the user's line), whatever
    the front end's depth."""
    level, frame = 2, sys._getframe(1)  # stacklevel 2: warn's caller
    while frame is not None and _ours(frame.f_globals.get("__name__", "")):
        frame, level = frame.f_back, level + 1  # type: ignore[assignment]
    warnings.warn(message, category, stacklevel=level)
