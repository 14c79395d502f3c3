"""Flows of functions along a vector field, ``f ∘ Φ^t`` (paper Lemma 2.5): the operator
exponential in the Laplace–Beltrami basis (:func:`flow`) or on hat functions (:func:`flow_hat`),
and characteristics (:func:`flow_trace`), which keep ``f`` inside its range for any field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ._types import FloatArray
from .dec import face_areas
from .fvf import as_face_field, hat_operator
from .lb_basis import LBBasis
from .mesh import TriMesh
from .trace import Advected, advect_vertices, crossing_time, locate

__all__ = ["FLOW_STEP_CROSSINGS", "TracedFlow", "flow", "flow_hat", "flow_trace",
           "flow_trace_counted"]


def flow(lb: LBBasis, D: FloatArray, f: ArrayLike, t: float | ArrayLike) -> FloatArray:
    """``f ∘ Φ^t = exp(t D_V) f`` (Lemma 2.5) in the LB basis.

    Parameters
    ----------
    lb : LBBasis
    D : ndarray, shape (N_f, N_f)
        Spectral operator of the field (e.g. :func:`~fvfviz.core.fvf.spectral_operator`).
    f : array_like, shape (n,)
        Vertex values; only its projection on the ``N_f`` eigenfunctions is flowed.
    t : float or sequence of float

    Returns
    -------
    ndarray, shape (n,) for a scalar ``t``, else (len(t), n)
    """
    c = lb.project(np.asarray(f, dtype=np.float64))
    ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if not np.isfinite(ts).all():
        raise ValueError("flow times must be finite.")
    out = np.stack([lb.reconstruct(sla.expm(tk * D) @ c) for tk in ts])
    return out[0] if np.ndim(t) == 0 else out


#: ``t ‖D_V‖₁`` above which :func:`flow_hat` refuses (``expm_multiply``'s cost grows with it).
HAT_FLOW_MAX_NORM = 1e5


def flow_hat(mesh: TriMesh, field: ArrayLike, f: ArrayLike, t: float | ArrayLike) -> FloatArray:
    """``exp(t D_V) f`` with the sparse hat-basis operator (``expm_multiply``), no truncation.

    Not a usable flow on real meshes: ``D_V`` has eigenvalues with large positive real parts
    where vertex areas are tiny (cat-00: ~3e3), so ``exp(t D_V)`` grows without bound; compare
    with :func:`flow_trace`. Raises ``ValueError`` when ``|t| ‖D_V‖₁`` exceeds
    :data:`HAT_FLOW_MAX_NORM` (the cost of ``expm_multiply`` grows with it).

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face field (pointwise).
    f : array_like, shape (n,)
        Vertex values.
    t : float or sequence of float
    """
    D = hat_operator(mesh, field).tocsc()
    fa = np.asarray(f, dtype=np.float64)
    ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
    norm = float(abs(D).sum(axis=0).max()) * float(np.abs(ts).max())
    if norm > HAT_FLOW_MAX_NORM:
        raise ValueError(f"|t| * ||D_V||_1 = {norm:.3g} is too large for the hat-basis exponential "
                         f"(> {HAT_FLOW_MAX_NORM:g}); use method='trace'.")
    out = np.stack([spla.expm_multiply(tk * D, fa) for tk in ts])
    return out[0] if np.ndim(t) == 0 else out


#: Face crossings (at the typical speed) per step of :func:`flow_trace` beyond which a long flow
#: is composed of steps.
FLOW_STEP_CROSSINGS = 128
#: The quantile of the faces' crossing times (:func:`~fvfviz.core.trace.crossing_time`) a step
#: is measured in: a low one, so the fast lines of a field whose speed varies do not make the
#: step's trace long.
FLOW_STEP_QUANTILE = 0.1
#: A composed point farther from the surface than this many ``√(2 A)`` of the face found (the
#: step's images of its face's corners are far apart: the flow splits there) takes the image of
#: its nearest corner instead.
COMPOSE_OFF_SURFACE = 0.5


@dataclass(frozen=True)
class TracedFlow:
    """``f ∘ Φ^t`` by characteristics (:func:`flow_trace_counted`), with the work it took.

    Attributes
    ----------
    values : ndarray, shape (n,) for a scalar ``t``, else (len(t), n)
        The flowed vertex values (pointwise).
    unfinished : int
        Lines stopped by the crossing bound before their time was used up (0 normally).
    crossings : int
        Face crossings of all traced lines (the tracer's count, over both directions).
    located : int
        Points placed on the surface by the composition (one per vertex, time and step).
    steps : ndarray of int, shape (len(t),)
        Composed steps of each time (0: traced all the way).
    step_time : float
        The time of one composed step (``inf`` for a zero field).
    """

    values: FloatArray
    unfinished: int
    crossings: int
    located: int
    steps: NDArray[np.int64]
    step_time: float


def flow_trace(mesh: TriMesh, field: ArrayLike, f: ArrayLike, t: float | ArrayLike, *,
               step_crossings: int = FLOW_STEP_CROSSINGS) -> tuple[FloatArray, int]:
    """``f ∘ Φ^t`` by characteristics: :func:`flow_trace_counted` without the counts.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face field (pointwise).
    f : array_like, shape (n,)
        Vertex values.
    t : float or sequence of float
        Any signs (negative times flow along ``-V``).
    step_crossings : int
        Crossings per composed step (see :func:`flow_trace_counted`).

    Returns
    -------
    values : ndarray, shape (n,) for a scalar ``t``, else (len(t), n)
    unfinished : int
        Lines stopped by the crossing bound before their time was used up (0 normally).
    """
    r = flow_trace_counted(mesh, field, f, t, step_crossings=step_crossings)
    return r.values, r.unfinished


def flow_trace_counted(mesh: TriMesh, field: ArrayLike, f: ArrayLike, t: float | ArrayLike, *,
                       step_crossings: int = FLOW_STEP_CROSSINGS) -> TracedFlow:
    """``f ∘ Φ^t`` by characteristics: each vertex follows its exact flow line of the
    piecewise-constant field (:func:`~fvfviz.core.trace.advect_vertices`) and takes the
    barycentric interpolation of ``f`` where it ends (semi-Lagrangian).

    Stable for any field and time: every value is a convex combination of values of ``f``, so the
    result stays in ``[min f, max f]``. Second order in the mesh size on spheres.

    A time longer than ``step_crossings`` typical face crossings
    (:func:`~fvfviz.core.trace.crossing_time`) is composed of equal steps ``Δt``,
    ``t = r + S Δt``: the vertices are traced once for ``r`` and once for ``Δt``, and each of the
    ``S`` steps moves a point ``p`` (in a face with corners ``v_j``, weights ``b_j``) to the
    surface point nearest to ``Σ b_j Φ^Δt(v_j)`` (the step map interpolated, not the values:
    ``f`` is sampled once, at the end, so long flows do not smooth it; a rotation is moved exactly
    up to the faces' flatness). Where the images of a face's corners are far apart (the flow
    splits there), the point takes the image of its nearest corner. The work is the two traces
    (at most ``2 n step_crossings`` crossings at the typical speed) plus one located point per
    vertex and step: linear in ``t`` with a small constant.

    Parameters
    ----------
    mesh : TriMesh
    field : array_like, shape (m, 3)
        Per-face field (pointwise).
    f : array_like, shape (n,)
        Vertex values.
    t : float or sequence of float
        Any signs (negative times flow along ``-V``).
    step_crossings : int
        Crossings per step (see above), ≥ 1.

    Returns
    -------
    TracedFlow
    """
    if isinstance(step_crossings, bool) or not isinstance(step_crossings, (int, np.integer)) \
            or step_crossings < 1:
        raise ValueError(f"step_crossings must be an int >= 1, got {step_crossings!r}.")
    fa = np.asarray(f, dtype=np.float64)
    if fa.shape != (mesh.n_vertices,):
        raise ValueError(f"f must have one value per vertex, shape ({mesh.n_vertices},); "
                         f"got {fa.shape}.")
    ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if ts.ndim != 1 or not np.isfinite(ts).all():
        raise ValueError("flow times must be finite (a number or a 1-D sequence).")
    V = as_face_field(mesh, field)
    dt = step_crossings * crossing_time(mesh, V, quantile=FLOW_STEP_QUANTILE)
    out = np.empty((ts.size, mesh.n_vertices))
    all_steps = np.zeros(ts.size, dtype=np.int64)
    unfinished = crossings = located = 0
    for sign in (1.0, -1.0):
        idx = np.flatnonzero(ts >= 0 if sign > 0 else ts < 0)
        if not idx.size:
            continue
        mag = np.abs(ts[idx])
        steps = (np.floor(mag / dt).astype(np.int64) if math.isfinite(dt)
                 else np.zeros(idx.size, dtype=np.int64))
        rest = mag - steps * dt
        composed = bool(steps.max() > 0)
        # one trace for the rests and, last, the step (advect_vertices continues the lines)
        advs = advect_vertices(mesh, sign * V, np.append(rest, dt) if composed else rest)
        unfinished = max(unfinished, max(a.unfinished for a in advs))
        crossings += advs[-1].crossings
        ends = advs[:idx.size]
        if composed:
            ends, n_located = _compose(mesh, advs[-1], ends, steps)
            located += n_located
        for i, end in zip(idx, ends, strict=True):
            out[i] = end.interpolate(mesh, fa)
        all_steps[idx] = steps
    values = out[0] if np.ndim(t) == 0 else out
    return TracedFlow(values, unfinished, crossings, located, all_steps, float(dt))


def _compose(mesh: TriMesh, step: Advected, rests: list[Advected], steps: NDArray[np.int64]
             ) -> tuple[list[Advected], int]:
    """The end points of ``Φ^r ∘ (Φ^Δt)^S`` from every vertex, for each time's rest map
    ``rests[i]`` and ``steps[i]`` (see :func:`flow_trace_counted`): the first step exact (the
    traced ``step``, so the interpolation never happens where the lines leave a source), the
    other steps and the rest by interpolating the maps; all times at once. Returns the ends and
    the number of points located."""
    n, T = mesh.n_vertices, len(rests)
    tree = cKDTree(mesh.vertices[mesh.faces].mean(axis=1))
    scale = COMPOSE_OFF_SURFACE * np.sqrt(2.0 * face_areas(mesh))
    located = 0

    def apply(vmap: Advected, images: FloatArray, faces: NDArray[np.int64], bary: FloatArray
              ) -> tuple[NDArray[np.int64], FloatArray]:
        """The vertex map ``vmap`` (images: its points in 3-D) interpolated at the points."""
        nonlocal located
        corners = mesh.faces[faces]  # (c, 3) vertices
        q = np.einsum("cj,cjk->ck", bary, images[corners])
        nearest = corners[np.arange(faces.size), np.argmax(bary, axis=1)]
        fc, bc, dist = locate(mesh, q, start=vmap.faces[nearest], tree=tree)
        far = dist > scale[fc]
        if far.any():  # the map splits across this face: follow the nearest corner
            fc[far], bc[far] = vmap.faces[nearest[far]], vmap.bary[nearest[far]]
        located += faces.size
        return fc, bc

    images = step.points(mesh)  # Φ^Δt of every vertex, (n, 3)
    faces = np.tile(step.faces, T)
    bary = np.tile(step.bary, (T, 1))
    left = np.repeat(steps - 1, n)
    while (go := np.flatnonzero(left > 0)).size:
        faces[go], bary[go] = apply(step, images, faces[go], bary[go])
        left[go] -= 1
    ends = []
    for k, (rest, s) in enumerate(zip(rests, steps, strict=True)):
        sl = slice(k * n, (k + 1) * n)
        if s == 0:
            ends.append(rest)
            continue
        fk, bk = apply(rest, rest.points(mesh), faces[sl], bary[sl])
        ends.append(Advected(fk, bk, rest.unfinished, rest.crossings))
    return ends, located
