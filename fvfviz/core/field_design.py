"""Field design as one stacked least-squares problem (paper Sections 5.1 and 5.3): direction,
zero and singularity constraints, Killing, symmetry and anti-symmetry terms, on one shape or on
several shapes coupled by functional maps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike

from . import dec
from ._types import FloatArray
from .eigsolve import canonical_signs
from .mesh import TriMesh
from .singularities import singularity_directions
from .space import FVFSpace

__all__ = ["DEFAULT_SINGULARITY_SMOOTHNESS", "SMOOTHNESS_ORDER", "ZERO_MEAN_WEIGHT",
           "default_singularity_radius", "design", "dirichlet_rows", "joint_design",
           "tangent_direction"]


#: Weight of the smoothness term of :func:`design` when singularities are prescribed.
DEFAULT_SINGULARITY_SMOOTHNESS = 10.0

#: Order of the smoothness energy of :func:`design` (see :func:`dirichlet_rows`): 2, the
#: Laplacian energy ``‖Δω‖²``. With the Dirichlet energy (order 1) the far field of a few
#: prescribed singularities keeps enough high basis fields to cross zero in ± pairs.
SMOOTHNESS_ORDER = 2


def _smallest_generalized(Q: FloatArray, G: FloatArray, n: int) -> tuple[FloatArray, FloatArray]:
    """The n smallest eigenpairs of ``Q a = μ G a`` (G positive definite), canonical signs."""
    mu, vecs = sla.eigh(0.5 * (Q + Q.T), 0.5 * (G + G.T))
    vecs = canonical_signs(vecs[:, :n])
    return np.maximum(mu[:n], 0.0), vecs


def default_singularity_radius(space: FVFSpace) -> float:
    """Radius at which :func:`design` imposes a prescribed singularity's winding: a quarter of
    the shortest wavelength ``2π / √λ`` among the basis fields (smaller circles are not resolved by
    the basis), at least three mean edge lengths. It is a geodesic radius, shrunk at each
    singularity where the surface is thinner (see
    :func:`~fvfviz.core.singularities.singularity_ring`), so it works at thin parts too.

    Parameters
    ----------
    space : FVFSpace
    """
    lam = float(space.basis.evals.max())
    wavelength = 2 * math.pi / math.sqrt(lam) if lam > 0 else space.mesh.bbox_diagonal
    return max(0.25 * wavelength, 3 * space.mesh.mean_edge_length)


def dirichlet_rows(space: FVFSpace, *, order: int = 1) -> FloatArray:
    """``R`` with ``‖R a‖² = Σ_i (λ_i / λ_max)^order a_i²``, shape (N_D, N_D), diagonal.

    Each basis field is a unit-L2 eigenfield of the Hodge Laplacian ``Δ = dδ + δd`` with
    eigenvalue ``λ_i`` (harmonic fields have 0), and the fields are L2-orthogonal on a closed
    mesh, so for the field ``ω = Σ a_i ψ_i`` this is ``⟨ω, Δ^order ω⟩ / λ_max^order``:
    ``order = 1`` the Dirichlet energy ``‖dω‖² + ‖δω‖²``, ``order = 2`` the Laplacian energy
    ``‖Δω‖²`` (a bi-Laplacian smoothness). Integrated quantities, normalized by the largest
    eigenvalue so the rows are O(1).

    Parameters
    ----------
    space : FVFSpace
    order : int, default: 1
    """
    lam = np.maximum(np.asarray(space.basis.evals, dtype=np.float64), 0.0)
    top = float(lam.max())
    return np.diag((lam / top) ** (0.5 * order) if top > 0 else lam)


#: Weight of a prescribed singularity's zero (the field at its vertex), relative to the rows
#: of its model directions.
ZERO_MEAN_WEIGHT = 10.0


def _vertex_value_rows(space: FVFSpace, vertex: int) -> FloatArray:
    """``R`` with ``R a`` the field at ``vertex``: the area-weighted mean of its one-ring's face
    vectors, shape (3, N_D). Zero there puts the field's zero at the vertex without making its
    derivative vanish (zero vectors on each face would, leaving the one-ring's directions, and
    so the vertex's index, to round-off)."""
    faces = np.asarray(space.mesh.vertex_faces[vertex], dtype=np.int64)
    w = dec.face_areas(space.mesh)[faces]
    psi = space.basis.at_faces(faces)  # (N_D, k, 3)
    return np.einsum("k,dkc->cd", w / w.sum(), psi)


def tangent_direction(mesh: TriMesh, normals: FloatArray, face: int, vec: ArrayLike
                      ) -> tuple[int, FloatArray]:
    """A prescribed direction checked: the face id and the vector's tangential part, shape (3,).

    Parameters
    ----------
    mesh : TriMesh
    normals : ndarray, shape (m, 3)
        Unit face normals.
    face : int
    vec : array_like, shape (3,)
        World coordinates.

    Raises
    ------
    ValueError
        For a face out of range, a vector that is not three finite numbers, or one along the
        face's normal (no tangential part).
    """
    face = int(face)
    if not 0 <= face < mesh.n_faces:
        raise ValueError(f"direction constraint at face {face}: faces are 0..{mesh.n_faces - 1}.")
    v = np.asarray(vec, dtype=np.float64)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"direction at face {face} must be a finite 3-vector, got {v!r}.")
    n = normals[face]
    t = v - np.dot(v, n) * n
    if np.linalg.norm(t) <= 1e-6 * np.linalg.norm(v):
        raise ValueError(f"the direction at face {face} is along the face's normal "
                         f"{np.round(n, 4).tolist()}: it has no tangential part to prescribe.")
    return face, t


def _check_weight(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}.")
    w = float(value)
    if not (math.isfinite(w) and w >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}.")
    return w


def _constraint_rows(space: FVFSpace, *, directions: Sequence[tuple[int, ArrayLike]] = (),
                     zeros: Sequence[int] = (), killing: float = 0.0,
                     symmetries: Sequence[tuple[FloatArray, float]] = (),
                     antisymmetries: Sequence[tuple[FloatArray, float]] = (),
                     singularities: Sequence[tuple[int, str]] = (),
                     direction_weight: float = 1.0, zero_weight: float = 1.0,
                     singularity_weight: float = 1.0, singularity_radius: float | None = None,
                     smoothness: float | None = None
                     ) -> tuple[list[FloatArray], list[FloatArray], bool]:
    mesh = space.mesh
    smoothness = (DEFAULT_SINGULARITY_SMOOTHNESS if singularities else 0.0) \
        if smoothness is None else _check_weight(smoothness, "smoothness")
    killing = _check_weight(killing, "killing")
    direction_weight = _check_weight(direction_weight, "direction_weight")
    zero_weight = _check_weight(zero_weight, "zero_weight")
    singularity_weight = _check_weight(singularity_weight, "singularity_weight")
    if singularities:
        radius = (default_singularity_radius(space) if singularity_radius is None
                  else _check_weight(singularity_radius, "singularity_radius"))
        sing_dirs: list[tuple[int, FloatArray]] = []
        for vtx, kind in singularities:
            vtx = int(vtx)
            if not 0 <= vtx < mesh.n_vertices:
                raise ValueError(f"singularity at vertex {vtx}: vertices are 0..{mesh.n_vertices - 1}.")
            sing_dirs += singularity_directions(mesh, vtx, kind, radius=radius)
    rows: list[FloatArray] = []
    rhs: list[FloatArray] = []
    inhom = False
    area = float(dec.face_areas(mesh).sum())
    # field values are per unit L2 norm ~ 1/sqrt(area); scale rows to be O(1)
    s = math.sqrt(area)
    normals = dec.face_normals(mesh)
    pointwise: list[tuple[int, float, FloatArray]] = []  # (face, weight, wanted vector)
    for face, vec in directions:
        face, t = tangent_direction(mesh, normals, face, vec)
        pointwise.append((face, direction_weight, t))
        inhom = inhom or bool(np.any(t != 0))
    if singularities:
        pointwise += [(int(face), singularity_weight, v) for face, v in sing_dirs]
        inhom = True
    if zeros:
        vf = mesh.vertex_faces
        for vtx in zeros:
            vtx = int(vtx)
            if not 0 <= vtx < mesh.n_vertices:
                raise ValueError(f"zero constraint at vertex {vtx}: vertices are 0..{mesh.n_vertices - 1}.")
            pointwise += [(int(face), zero_weight, np.zeros(3)) for face in vf[vtx]]
    if pointwise:
        # the basis fields on the constrained faces only (a lazy basis never builds N_D x m x 3)
        psi = space.basis.at_faces(np.array([face for face, _, _ in pointwise]))
        for k, (_, wgt, want) in enumerate(pointwise):
            rows.append(wgt * s * psi[:, k, :].T)
            rhs.append(wgt * want)
    for vtx, _ in singularities:
        rows.append(ZERO_MEAN_WEIGHT * singularity_weight * s * _vertex_value_rows(space, int(vtx)))
    if killing:
        rows.append(killing * space.commutator_columns())
    if smoothness:
        rows.append(smoothness * dirichlet_rows(space, order=SMOOTHNESS_ORDER))
    for S, wgt in symmetries:
        rows.append(_check_weight(wgt, "a symmetry's weight")
                    * space.commutator_columns(_check_fmap(space, S)))
    for S, wgt in antisymmetries:
        rows.append(_check_weight(wgt, "an antisymmetry's weight")
                    * space.commutator_columns(_check_fmap(space, S), sign=-1.0))
    rhs.extend(np.zeros(r.shape[0]) for r in rows[len(rhs):])
    return rows, rhs, inhom


def _check_fmap(space: FVFSpace, S: ArrayLike) -> FloatArray:
    Sm = np.asarray(S, dtype=np.float64)
    k = space.n_functions
    if Sm.shape != (k, k):
        raise ValueError(f"a self-map's functional map must be ({k}, {k}) (N_f × N_f), got {Sm.shape}.")
    return Sm


def _solve_stacked(rows: list[FloatArray], rhs: list[FloatArray], gram: FloatArray, inhom: bool,
                   ) -> tuple[FloatArray, float]:
    if not rows:
        raise ValueError("no constraints given: pass directions, zeros, killing or symmetries.")
    A = np.concatenate(rows, axis=0)
    b = np.concatenate(rhs)
    if inhom:
        x, *_ = np.linalg.lstsq(A, b, rcond=None)
    else:
        # homogeneous: the unit-L2 field with the smallest residual
        _, vecs = _smallest_generalized(A.T @ A, gram, 1)
        x = vecs[:, 0]
    nb = float(np.linalg.norm(b)) or float(np.linalg.norm(A @ x)) or 1.0
    return np.asarray(x, dtype=np.float64), float(np.linalg.norm(A @ x - b) / nb)


def design(space: FVFSpace, *, directions: Sequence[tuple[int, ArrayLike]] = (),
           zeros: Sequence[int] = (), killing: float = 0.0,
           symmetries: Sequence[tuple[ArrayLike, float]] = (),
           antisymmetries: Sequence[tuple[ArrayLike, float]] = (),
           singularities: Sequence[tuple[int, str]] = (),
           direction_weight: float = 1.0, zero_weight: float = 1.0,
           singularity_weight: float = 1.0, singularity_radius: float | None = None,
           smoothness: float | None = None) -> tuple[FloatArray, float]:
    """Design a field by one stacked least-squares solve ``W a = c`` (paper Section 5.1).

    Parameters
    ----------
    space : FVFSpace
    singularity_radius : float, optional
        Radius of the ring of model directions around each singularity.
    directions : sequence of (face, vector)
        ``V(face) = vector`` (world coordinates; projected on the face).
    zeros : sequence of int
        Vertices where the field vanishes (singularities): ``V = 0`` on every face around them.
    killing : float
        Weight of ``‖D_V Λ - Λ D_V‖`` (Λ normalized by its largest eigenvalue).
    symmetries, antisymmetries : sequence of (fmap, weight)
        ``‖D_V S ∓ S D_V‖`` for functional maps ``S`` of self-maps (``N_f × N_f``).
    singularities : sequence of (vertex, kind)
        A singularity of index +1 (``"source"``, ``"sink"``, ``"vortex"``,
        ``"clockwise vortex"``) or -1 (``"saddle"``) at a vertex: the field at the vertex
        (the area-weighted mean over its one-ring) is 0, with weight
        :data:`ZERO_MEAN_WEIGHT` × ``singularity_weight``, and the model field's unit
        directions are imposed on faces of the geodesic circle at ``singularity_radius``
        (default :func:`default_singularity_radius`); see
        :func:`~fvfviz.core.singularities.singularity_directions`.
    direction_weight, zero_weight, singularity_weight : float
    smoothness : float, optional
        Weight ``w`` of the term ``w² Σ_i (λ_i / λ_max)² a_i² = w² ‖Δω‖² / λ_max²``, the
        Laplacian energy of the field (:func:`dirichlet_rows` with order
        :data:`SMOOTHNESS_ORDER`): it picks, among the fields that meet the constraints about
        as well, the smoothest one, instead of the minimum-norm coefficient vector (which
        weighs the highest basis fields as much as the lowest, and puts ± pairs of spurious
        singular points wherever they cancel). Default
        :data:`DEFAULT_SINGULARITY_SMOOTHNESS` when ``singularities`` are prescribed, else 0
        (the paper's plain least squares).

    Returns
    -------
    coeffs : ndarray, shape (N_D,)
        If every constraint is homogeneous the unit-L2 field with the smallest residual.
    relative_residual : float
    """
    rows, rhs, inhom = _constraint_rows(
        space, directions=directions, zeros=zeros, killing=killing,
        symmetries=[(np.asarray(S, float), w) for S, w in symmetries],
        antisymmetries=[(np.asarray(S, float), w) for S, w in antisymmetries],
        singularities=singularities, direction_weight=direction_weight, zero_weight=zero_weight,
        singularity_weight=singularity_weight, singularity_radius=singularity_radius,
        smoothness=smoothness)
    return _solve_stacked(rows, rhs, space.gram, inhom)


def joint_design(spaces: Sequence[FVFSpace], constraints: Sequence[dict],
                 couplings: Sequence[tuple[int, int, ArrayLike, float]]
                 ) -> tuple[list[FloatArray], float]:
    """Design fields on several shapes at once (paper Section 5.3, Fig. 12).

    Parameters
    ----------
    spaces : sequence of FVFSpace
    constraints : sequence of dict
        Keyword arguments of :func:`design` for each space (may be empty dicts).
    couplings : sequence of (i, j, fmap_ij, weight)
        ``‖D_j C - C D_i‖`` with ``C = fmap_ij`` mapping coefficients on shape i to shape j
        (``N_f(j) × N_f(i)``, e.g. ``fmap_from_p2p(lb_j, lb_i, p2p_ji)``).

    Returns
    -------
    coeffs : list of ndarray
        One coefficient vector per space.
    relative_residual : float
    """
    if len(constraints) != len(spaces):
        raise ValueError("give one constraints dict per space.")
    sizes = [s.n_basis_fields for s in spaces]
    offs = np.concatenate([[0], np.cumsum(sizes)])
    total = int(offs[-1])
    rows: list[FloatArray] = []
    rhs: list[FloatArray] = []
    inhom = False
    for k, (sp_k, cons) in enumerate(zip(spaces, constraints, strict=True)):
        r, b, ih = _constraint_rows(sp_k, **cons)
        inhom = inhom or ih
        for rr, bb in zip(r, b, strict=True):
            full = np.zeros((rr.shape[0], total))
            full[:, offs[k]:offs[k + 1]] = rr
            rows.append(full)
            rhs.append(bb)
    for i, j, C, wgt in couplings:
        Cm = np.asarray(C, dtype=np.float64)
        si, sj = spaces[i], spaces[j]
        if Cm.shape != (sj.n_functions, si.n_functions):
            raise ValueError(f"coupling ({i}, {j}) needs a ({sj.n_functions}, {si.n_functions}) "
                             f"functional map, got {Cm.shape}.")
        Aj = np.einsum("dkl,lm->dkm", sj.ops, Cm).reshape(sj.n_basis_fields, -1).T
        Ai = np.einsum("kl,dlm->dkm", Cm, si.ops).reshape(si.n_basis_fields, -1).T
        full = np.zeros((Aj.shape[0], total))
        full[:, offs[j]:offs[j + 1]] = wgt * Aj
        full[:, offs[i]:offs[i + 1]] = -wgt * Ai
        rows.append(full)
        rhs.append(np.zeros(Aj.shape[0]))
    gram = sla.block_diag(*[s.gram for s in spaces])
    x, res = _solve_stacked(rows, rhs, gram, inhom)
    return [x[offs[k]:offs[k + 1]] for k in range(len(spaces))], res
