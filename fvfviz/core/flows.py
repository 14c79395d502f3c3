"""Flows of functions along a vector field, ``f ∘ Φ^t`` (paper Lemma 2.5): the operator
exponential in the Laplace–Beltrami basis (:func:`flow`) or on hat functions (:func:`flow_hat`),
and characteristics (:func:`flow_trace`), which keep ``f`` inside its range for any field.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike

from ._types import FloatArray
from .fvf import as_face_field, hat_operator
from .lb_basis import LBBasis
from .mesh import TriMesh
from .trace import advect_vertices, crossing_time

__all__ = ["flow", "flow_hat", "flow_trace"]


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


#: Face crossings per step of :func:`flow_trace` beyond which a long flow is composed of steps.
FLOW_STEP_CROSSINGS = 128


def flow_trace(mesh: TriMesh, field: ArrayLike, f: ArrayLike, t: float | ArrayLike, *,
               step_crossings: int = FLOW_STEP_CROSSINGS) -> tuple[FloatArray, int]:
    """``f ∘ Φ^t`` by characteristics: each vertex follows its exact flow line of the
    piecewise-constant field for time ``t`` (:func:`~fvfviz.core.trace.advect_vertices`) and
    takes the barycentric interpolation of ``f`` there (semi-Lagrangian).

    Stable for any field and time: every value is a convex combination of values of ``f``, so the
    result stays in ``[min f, max f]``. Second order in the mesh size on spheres. A time longer
    than ``step_crossings`` typical face crossings (:func:`~fvfviz.core.trace.crossing_time`) is
    composed of equal steps ``Δt``: ``f ∘ Φ^t = P^S (f ∘ Φ^r)`` with ``P`` the sparse
    interpolation matrix of one step, ``t = S Δt + r``, so the cost no longer grows with ``t``
    (each step interpolates once more, which smooths ``f`` slightly).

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
        Crossings per step (see above).

    Returns
    -------
    values : ndarray, shape (n,) for a scalar ``t``, else (len(t), n)
    unfinished : int
        Lines stopped by the crossing bound before their time was used up (0 normally).
    """
    fa = np.asarray(f, dtype=np.float64)
    ts = np.atleast_1d(np.asarray(t, dtype=np.float64))
    if not np.isfinite(ts).all():
        raise ValueError("flow times must be finite.")
    V = as_face_field(mesh, field)
    dt = step_crossings * crossing_time(mesh, V)
    out = np.empty((ts.size, mesh.n_vertices))
    unfinished = 0
    for sign in (1.0, -1.0):
        idx = np.flatnonzero(ts >= 0 if sign > 0 else ts < 0)
        if not idx.size:
            continue
        mag = np.abs(ts[idx])
        steps = np.floor(mag / dt).astype(np.int64) if math.isfinite(dt) else np.zeros(idx.size, int)
        rest = mag - steps * dt
        advs = advect_vertices(mesh, sign * V, rest)
        P = None
        if steps.max() > 0:
            one = advect_vertices(mesh, sign * V, [dt])[0]
            unfinished = max(unfinished, one.unfinished)
            P = one.matrix(mesh)
        for i, k, adv in zip(idx, steps, advs, strict=True):
            g = adv.interpolate(mesh, fa)
            for _ in range(int(k)):
                g = P @ g  # type: ignore[operator]
            out[i] = g
            unfinished = max(unfinished, adv.unfinished)
    return (out[0] if np.ndim(t) == 0 else out), unfinished
