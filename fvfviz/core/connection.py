"""Fields with exactly the prescribed singularities: the smoothest unit field of a trivial
connection (Crane, Desbrun and Schröder, *Trivial Connections on Discrete Surfaces*, SGP 2010).

A per-face unit field is an angle ``θ_f`` in each face's frame (``e1`` along the face's first
edge, ``e2 = n × e1``). Crossing an interior edge ``e`` from face ``f = edge_faces[e, 0]`` to
``g = edge_faces[e, 1]``, the discrete Levi-Civita transport (unfolding about the edge) maps
angles by ``θ ↦ θ + ρ_e``; the field's *turn* across the edge is
``δ_e = θ_g - θ_f - ρ_e`` (mod 2π). Around an interior vertex ``v`` the turns sum to
``2π k_v - K_v`` with ``k_v`` the vertex's index and ``K_v`` its angle defect, the discrete index
of :mod:`fvfviz.core.singularities`. So a field with indices ``k`` is a choice of turns ``δ``
with

* ``Σ_{e around v} ±δ_e = 2π k_v - K_v`` at every interior vertex,
* ``Σ_{e along γ} ±(ρ_e + δ_e) ∈ 2πZ`` around every hole (a boundary loop, all but one per
  piece) and every homology generator γ (the field closes up),

and any such δ gives the field by transporting one face's vector along a spanning tree of the
faces. Among them this module takes the one of least energy ``Σ_e δ_e² / c_e`` with ``c_e``
the edge's cotan weight ``|e*| / |e|`` (the DEC Hodge star of dual 1-forms; clamped below at
:data:`MIN_COTAN` on non-Delaunay edges) — the Dirichlet energy ``∫ |∇θ|²`` of the angle. With
these weights the field of a source and a sink at the poles of a surface of revolution is the
meridian field to 0.2° (other weights leave a twist: 18° with barycentric dual lengths).
Its indices are exactly the prescribed ones: no other vertex is singular (a closed
piece whose prescribed indices do not sum to its Euler characteristic gets the missing ones
placed as far from the others as it can be, see :func:`connection_design`).

The kind of an index +1 singularity (source, sink, vortex) and prescribed directions are then
met by rotating the field by a face function ``y`` (harmonic in the same energy, fixed on the
constrained faces: on the faces within :data:`PHASE_RINGS` rings of a singularity the field's
angle to the radial direction becomes the kind's, so the field there is the model's):
a single-valued rotation changes no index, and since exact rotations are
orthogonal to the connection's part in that energy, the result minimizes the total energy under
all the constraints.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import csgraph

from . import dec
from ._types import FloatArray, IntArray
from .field_basis import interior_vertices
from .field_design import tangent_direction
from .harmonic import spanning_forest
from .lanczos import factorize_spd
from .mesh import TriMesh
from .singularities import SINGULARITY_KINDS, geodesic_distances

__all__ = [
    "KIND_PHASES",
    "ConnectionDesign",
    "connection_design",
    "face_frames",
    "transport_angles",
]

#: The angle of an index +1 singularity's field from the radial direction, by kind
#: (counter-clockwise about the normal).
KIND_PHASES: dict[str, float] = {"source": 0.0, "sink": math.pi, "vortex": 0.5 * math.pi,
                                 "clockwise vortex": -0.5 * math.pi}

#: Cotan weights below this (non-Delaunay edges: negative) count as this: the energy of a turn
#: ``δ`` across an edge is ``δ² / max(cot, MIN_COTAN)``.
MIN_COTAN = 1e-2

#: Largest turn of the field across an edge that :func:`connection_design` accepts before
#: raising the weights of the large turns (radians; a turn of π would change an index).
MAX_TURN = 0.75 * math.pi

#: At most this many re-weighted solves.
REWEIGHT_STEPS = 8

#: Rings of faces around a singularity on which its kind's phase is imposed.
PHASE_RINGS = 3
#: ... on those of them whose normal is within ``acos(PHASE_MIN_COS)`` of the vertex's.
PHASE_MIN_COS = 0.7


@dataclass(frozen=True)
class ConnectionDesign:
    """A field of prescribed singularities.

    Attributes
    ----------
    field : ndarray, shape (m, 3)
        Per-face field (pointwise, tangent). Its direction is the trivial connection's; its
        norm is 1 away from the singularities, falls to 0 at them (``tanh`` of the geodesic
        distance over :attr:`taper_radius`), scaled as :func:`connection_design` says.
    index : ndarray of int, shape (n,)
        The index at every vertex, as imposed (``singularities(mesh, field).index`` equals it).
    forced : ndarray of int, shape (k,)
        Vertices given a singularity because a closed piece's prescribed indices did not sum to
        its Euler characteristic (Poincaré–Hopf).
    energy : float
        ``Σ_e w_e δ_e²`` of the final field's turns (dimensionless).
    direction_error : float
        Largest angle (radians) between the field and a prescribed direction (0 if none).
    taper_radius : float
    """

    field: FloatArray
    index: IntArray
    forced: IntArray
    energy: float
    direction_error: float
    taper_radius: float


def face_frames(mesh: TriMesh) -> tuple[FloatArray, FloatArray]:
    """Per-face orthonormal tangent frames: ``e1`` along the edge from the face's first corner
    to its second, ``e2 = n × e1``; each of shape (m, 3).

    Parameters
    ----------
    mesh : TriMesh
    """
    x, f = mesh.vertices, mesh.faces
    e1 = x[f[:, 1]] - x[f[:, 0]]
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    return e1, np.cross(dec.face_normals(mesh), e1)


def _angle_in(frames: tuple[FloatArray, FloatArray], faces: NDArray, v: FloatArray) -> FloatArray:
    e1, e2 = frames
    return np.arctan2(np.einsum("ij,ij->i", v, e2[faces]), np.einsum("ij,ij->i", v, e1[faces]))


def _wrap(a: ArrayLike) -> FloatArray:
    """Angles to ``[-π, π)``."""
    return (np.asarray(a, dtype=np.float64) + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class _Dual:
    """The interior edges as dual edges ``f → g`` with their transport angle and weight."""

    edges: IntArray  # (k,) interior edge ids
    f: IntArray
    g: IntArray
    rho: FloatArray
    weight: FloatArray


def transport_angles(mesh: TriMesh) -> tuple[IntArray, FloatArray]:
    """The discrete Levi-Civita transport across every interior edge.

    Parameters
    ----------
    mesh : TriMesh

    Returns
    -------
    edges : ndarray of int, shape (k,)
        Interior edge ids; the transport goes from ``edge_faces[e, 0]`` to ``edge_faces[e, 1]``.
    rho : ndarray, shape (k,)
        An angle measured in the first face's frame (:func:`face_frames`) plus ``rho`` is the
        same direction, unfolded about the edge, in the second face's frame.
    """
    dual = _dual(mesh)
    return dual.edges, dual.rho


def _dual(mesh: TriMesh) -> _Dual:
    ef = mesh.edge_faces
    inner = np.flatnonzero((ef >= 0).all(axis=1)).astype(np.int64)
    f, g = ef[inner, 0].astype(np.int64), ef[inner, 1].astype(np.int64)
    x = mesh.vertices
    t = x[mesh.edges[inner, 1]] - x[mesh.edges[inner, 0]]
    frames = face_frames(mesh)
    rho = _wrap(_angle_in(frames, g, t) - _angle_in(frames, f, t))
    cot = dec.cotan_weights(mesh)[inner]
    return _Dual(inner, f, g, rho, 1.0 / np.maximum(cot, MIN_COTAN))


def _vertex_loops(mesh: TriMesh, dual: _Dual) -> sp.csr_matrix:
    """``A`` of shape (n, k): row v is the counter-clockwise walk around vertex v across its
    interior edges, +1 where it crosses a dual edge ``f → g`` forwards, -1 backwards. For a
    boundary vertex the walk is open (from one boundary edge's face to the other's)."""
    f = mesh.faces
    m = mesh.n_faces
    column = np.full(mesh.n_edges, -1, dtype=np.int64)
    column[dual.edges] = np.arange(dual.edges.size)
    face = np.repeat(np.arange(m), 3)
    k = np.tile(np.arange(3), m)
    # the next face counter-clockwise about corner k: across the edge opposite corner k+1
    edge = mesh.face_edges[face, (k + 1) % 3]
    col = column[edge]
    keep = col >= 0
    sign = np.where(mesh.edge_faces[edge, 0] == face, 1.0, -1.0)
    return sp.csr_matrix((sign[keep], (f.ravel()[keep], col[keep])),
                         shape=(mesh.n_vertices, dual.edges.size))


def _generator_cycles(mesh: TriMesh, dual: _Dual, node: IntArray) -> list[dict[int, float]]:
    """Dual cycles of a homology basis of the surface with each hole collapsed to a point
    (tree–cotree on that closed surface: ``node`` maps vertices to its nodes), as
    ``{column: ±1}``."""
    e = mesh.edges[dual.edges]
    tree = spanning_forest(int(node.max()) + 1, node[e[:, 0]], node[e[:, 1]])
    rest = np.flatnonzero(~tree)
    cot = spanning_forest(mesh.n_faces, dual.f[rest], dual.g[rest])
    gens = rest[~cot]
    if gens.size == 0:
        return []
    cotree = rest[cot]
    m = mesh.n_faces
    ids = sp.csr_matrix((np.r_[cotree, cotree] + 1.0,
                         (np.r_[dual.f[cotree], dual.g[cotree]],
                          np.r_[dual.g[cotree], dual.f[cotree]])), shape=(m, m))
    cycles = []
    for j in gens:
        # the cotree path from g back to f, then the generator edge f -> g
        _, pred = csgraph.breadth_first_order(ids, int(dual.f[j]), directed=False,
                                              return_predecessors=True)
        cyc: dict[int, float] = {int(j): 1.0}
        at = int(dual.g[j])
        while at != int(dual.f[j]):
            prev = int(pred[at])
            c = int(ids[at, prev]) - 1
            # walking at -> prev: forwards if the dual edge goes at -> prev
            cyc[c] = cyc.get(c, 0.0) + (1.0 if dual.f[c] == at else -1.0)
            at = prev
        cycles.append(cyc)
    return cycles


def _potentials(mesh: TriMesh, dual: _Dual, turn: FloatArray, roots: dict[int, float]
                ) -> tuple[FloatArray, FloatArray]:
    """Face angles ``θ`` with ``θ_g = θ_f + turn_e`` along a spanning forest of the dual edges
    (``θ = roots[face]`` at one face per piece), and every dual edge's mismatch
    ``θ_f + turn_e - θ_g``, shape (m,) and (k,)."""
    m = mesh.n_faces
    tree = np.flatnonzero(spanning_forest(m, dual.f, dual.g))
    r = np.fromiter(roots, dtype=np.int64, count=len(roots))
    rows = np.arange(tree.size + r.size)
    M = sp.csr_matrix((np.r_[np.ones(tree.size), -np.ones(tree.size), np.ones(r.size)],
                       (np.r_[rows[:tree.size], rows[:tree.size], rows[tree.size:]],
                        np.r_[dual.g[tree], dual.f[tree], r])), shape=(rows.size, m))
    rhs = np.r_[turn[tree], np.array([roots[int(q)] for q in r])]
    theta = spla.spsolve(M.tocsc(), rhs)
    return theta, theta[dual.f] + turn - theta[dual.g]


def _check_singularities(mesh: TriMesh, singularities: Sequence[tuple[int, str]]
                         ) -> list[tuple[int, str]]:
    out = []
    interior = interior_vertices(mesh)
    for v, kind in singularities:
        v = int(v)
        if kind not in SINGULARITY_KINDS:
            raise ValueError(f"singularity kind must be one of {sorted(SINGULARITY_KINDS)}, got "
                             f"{kind!r}.")
        if not 0 <= v < mesh.n_vertices:
            raise ValueError(f"singularity at vertex {v}: vertices are 0..{mesh.n_vertices - 1}.")
        if not interior[v]:
            raise ValueError(f"singularity at vertex {v}: it is on the boundary, where a "
                             "field has no index; choose an interior vertex.")
        out.append((v, kind))
    seen = [v for v, _ in out]
    if len(set(seen)) != len(seen):
        raise ValueError("two singularities at the same vertex: give each vertex one kind.")
    return out


def _hops(mesh: TriMesh, sources: Sequence[int]) -> FloatArray:
    """Edge-count distance from the nearest of ``sources``, shape (n,)."""
    e = mesh.edges
    n = mesh.n_vertices
    G = sp.csr_matrix((np.ones(e.shape[0]), (e[:, 0], e[:, 1])), shape=(n, n))
    return np.asarray(csgraph.dijkstra(G, directed=False, indices=list(sources), unweighted=True,
                                       min_only=True), dtype=np.float64)


class _Turns:
    """The least-energy turns for given vertex indices: ``δ = W⁻¹ Cᵀ λ``, ``C W⁻¹ Cᵀ λ = b``,
    with C the constraint rows (interior vertices, holes, generators) and one row per closed
    collapsed piece dropped (its equations sum to zero)."""

    def __init__(self, mesh: TriMesh, dual: _Dual) -> None:
        self.mesh, self.dual = mesh, dual
        A = _vertex_loops(mesh, dual)
        interior = interior_vertices(mesh)
        comp = mesh.vertex_components
        # nodes of the collapsed surface: interior vertices, then one per boundary loop
        node = np.full(mesh.n_vertices, -1, dtype=np.int64)
        iv = np.flatnonzero(interior)
        node[iv] = np.arange(iv.size)
        loops = mesh.boundary_loops
        for j, loop in enumerate(loops):
            node[loop] = iv.size + j
        n_nodes = iv.size + len(loops)
        P = sp.csr_matrix((np.ones(mesh.n_vertices), (node, np.arange(mesh.n_vertices))),
                          shape=(n_nodes, mesh.n_vertices))
        rows = (P @ A).tocsr()
        node_comp = np.empty(n_nodes, dtype=np.int64)
        node_comp[node] = comp
        # drop one row per piece: a hole's if it has one (the others' turning is then free),
        # else its last interior vertex's (the closed piece's equations sum to zero)
        drop = np.zeros(n_nodes, dtype=bool)
        for c in range(mesh.n_components):
            mine = np.flatnonzero(node_comp == c)
            holes = mine[mine >= iv.size]
            drop[holes[-1] if holes.size else mine[-1]] = True
        cycles = _generator_cycles(mesh, dual, node)
        G = sp.csr_matrix(([v for c in cycles for v in c.values()],
                           ([i for i, c in enumerate(cycles) for _ in c],
                            [col for c in cycles for col in c])),
                          shape=(len(cycles), dual.edges.size))
        keep = np.flatnonzero(~drop)
        self.C = sp.vstack([rows[keep], G]).tocsr()
        self.vertex_row = np.full(mesh.n_vertices, -1, dtype=np.int64)
        kept_row = np.full(n_nodes, -1, dtype=np.int64)
        kept_row[keep] = np.arange(keep.size)
        self.vertex_row[iv] = kept_row[:iv.size]
        self.n_interior_rows = int(np.count_nonzero(keep < iv.size))
        self.reweighted(dual.weight)

    def reweighted(self, weight: FloatArray) -> None:
        """Solve with these weights from now on (the constraint rows stay): one factorization
        of ``C W⁻¹ Cᵀ``."""
        self.winv = 1.0 / weight
        self.solve, _ = factorize_spd((self.C @ sp.diags(self.winv) @ self.C.T).tocsc())

    def rhs(self, k: IntArray) -> FloatArray:
        """Right-hand sides: ``2π k_v - K_v`` per kept interior vertex, the nearest-to-zero
        turning around holes and generators."""
        b = np.zeros(self.C.shape[0])
        defect = dec.angle_defects(self.mesh)
        r = self.vertex_row
        ok = r >= 0
        b[r[ok]] = 2 * math.pi * k[ok] - defect[ok]
        loops = self.C[self.n_interior_rows:] @ self.dual.rho
        b[self.n_interior_rows:] = -_wrap(loops)
        return b

    def turns(self, b: FloatArray) -> tuple[FloatArray, FloatArray]:
        lam = self.solve(b)
        return self.winv * (self.C.T @ lam), lam


def _place_forced(mesh: TriMesh, turns: _Turns, k: IntArray, fixed: list[int]) -> list[int]:
    """The indices Poincaré–Hopf requires on closed pieces, one ±1 at a time: at the vertex
    farthest (geodesic) from every other singularity of the piece; on a piece with none yet,
    where it lowers the energy most to first order (``s λ_u`` least, the missing index spread
    evenly: where the curvature gathers). The least-energy place for a forced +1 would be
    beside a prescribed -1, where the pair reads as neither."""
    chi = mesh.euler_characteristics
    comp = mesh.vertex_components
    forced: list[int] = []
    for c in np.flatnonzero(mesh.boundary_counts == 0):
        mine = comp == c
        while (deficit := int(chi[c]) - int(k[mine].sum())) != 0:
            s = 1 if deficit > 0 else -1
            others = [v for v in fixed + forced if mine[v]]
            if others:
                score = -geodesic_distances(mesh, others)
            else:
                b = turns.rhs(k)
                rows = turns.vertex_row[mine & (turns.vertex_row >= 0)]
                b[rows] += 2 * math.pi * deficit / max(int(mine.sum()), 1)
                _, lam = turns.turns(b)
                score = np.zeros(mesh.n_vertices)
                ok = turns.vertex_row >= 0
                score[ok] = s * lam[turns.vertex_row[ok]]
            score[~mine] = np.inf
            u = int(np.argmin(score))
            k[u] += s
            forced.append(u)
    return forced


def connection_design(mesh: TriMesh, *, singularities: Sequence[tuple[int, str]] = (),
                      directions: Sequence[tuple[int, ArrayLike]] = ()) -> ConnectionDesign:
    """The smoothest field with exactly the prescribed singularities (module docstring).

    Parameters
    ----------
    mesh : TriMesh
    singularities : sequence of (vertex, kind)
        Interior vertices and one of ``"source"``, ``"sink"``, ``"vortex"``,
        ``"clockwise vortex"`` (index +1, the kind sets the field's angle to the radial
        direction, :data:`KIND_PHASES`) or ``"saddle"`` (index -1).
    directions : sequence of (face, vector)
        Directions to follow (world coordinates, projected on the face; only the direction is
        used for the rotation, the mean length sets the field's scale).

    Returns
    -------
    ConnectionDesign
        The field has norm ``s · tanh(d / r)`` (``d`` the geodesic distance to the nearest
        singularity, ``r`` a tenth of ``√area``): ``s`` the directions' mean length if
        directions are given, else such that the field has unit L2 norm.

    Notes
    -----
    A closed piece whose prescribed indices do not sum to its Euler characteristic gets the
    difference as ±1 singularities (:attr:`ConnectionDesign.forced`), each placed at the
    vertex farthest from the others (where the curvature gathers, on a piece without any).
    On a piece with boundary the difference goes into the field's turning along the boundary.
    """
    sings = _check_singularities(mesh, singularities)
    frames = face_frames(mesh)
    normals = dec.face_normals(mesh)
    dirs: list[tuple[int, float, float]] = []  # (face, angle, length)
    for face_, vec in directions:
        face, t = tangent_direction(mesh, normals, face_, vec)
        dirs.append((face, float(_angle_in(frames, np.array([face]), t[None])[0]),
                     float(np.linalg.norm(t))))
    dual = _dual(mesh)
    turns = _Turns(mesh, dual)
    k = np.zeros(mesh.n_vertices, dtype=np.int64)
    for vertex, kind in sings:
        k[vertex] = SINGULARITY_KINDS[kind]
    forced = _place_forced(mesh, turns, k, [v for v, _ in sings])
    theta, turn = _bounded_field(mesh, dual, turns, turns.rhs(k), frames, sings, dirs)
    field = np.cos(theta)[:, None] * frames[0] + np.sin(theta)[:, None] * frames[1]
    energy = float(np.sum(dual.weight * turn**2))
    err = max((abs(float(_wrap(theta[f] - a))) for f, a, _ in dirs), default=0.0)
    area = dec.face_areas(mesh)
    radius = 0.1 * math.sqrt(float(area.sum()))
    sv = [v for v, _ in sings] + forced
    if sv:
        d = geodesic_distances(mesh, sv)
        d_face = np.where(np.isfinite(d), d, np.inf)[mesh.faces].mean(axis=1)
        field *= np.tanh(d_face / radius)[:, None]
    if dirs:
        field *= float(np.mean([length for _, _, length in dirs]))
    else:
        field /= math.sqrt(float(np.sum(area * np.einsum("ij,ij->i", field, field))))
    return ConnectionDesign(field, k, np.asarray(forced, dtype=np.int64), energy, err, radius)


def _bounded_field(mesh: TriMesh, dual: _Dual, turns: _Turns, b: FloatArray,
                   frames: tuple[FloatArray, FloatArray], sings: list[tuple[int, str]],
                   dirs: list[tuple[int, float, float]]) -> tuple[FloatArray, FloatArray]:
    """The face angles ``θ`` (shape (m,)) of the least-energy field, rotated to the kinds and
    directions, and its turns (shape (k,)), every turn below :data:`MAX_TURN`: where one is
    larger (a short edge takes a large turn cheaply) the weights of the large ones are raised
    by ``(|turn| / (MAX_TURN / 2))²`` and both solves repeated, at most
    :data:`REWEIGHT_STEPS` times. A turn of π or more would change the discrete index of its
    edge's end vertices."""
    roots = {int(f0): 0.0 for f0 in np.unique(mesh.face_components, return_index=True)[1]}
    weight = dual.weight
    turn = np.zeros(dual.edges.size)
    released: set[int] = set()
    for step in range(REWEIGHT_STEPS + 1):
        if step:
            big = np.abs(turn) >= MAX_TURN
            weight = weight * np.maximum(1.0, (np.abs(turn) / (0.5 * MAX_TURN)) ** 2)
            turns.reweighted(weight)
            # a kind's model is not imposed on the faces of a large turn (the model's radial
            # directions across a crease can disagree by more than the surface turns)
            released |= set(dual.f[big].tolist()) | set(dual.g[big].tolist())
        delta, _ = turns.turns(b)
        theta, mismatch = _potentials(mesh, dual, dual.rho + delta, roots)
        if np.abs(_wrap(mismatch)).max(initial=0.0) > 1e-6:
            raise RuntimeError("the trivial connection does not close up (internal error).")
        y = _rotation(mesh, dual, weight, frames, theta, sings, dirs, released)
        theta = theta + y
        # unwrapped: a turn's size, not modulo 2π, is what keeps the indices
        turn = delta + y[dual.g] - y[dual.f]
        if np.abs(turn).max(initial=0.0) < MAX_TURN:
            return theta, turn
    worst = int(np.argmax(np.abs(turn)))
    if abs(turn[worst]) < 0.95 * math.pi:
        return theta, turn
    a, c = mesh.edges[dual.edges[worst]]
    given = " and ".join(name for name, used in (("singularities", sings), ("directions", dirs))
                         if used) or "constraints"
    raise ValueError(f"no field with these {given} turns by less than π across the edge "
                     f"({a}, {c}): the mesh is too coarse there (refine it, repair degenerate "
                     f"triangles, or move the {given} apart).")


def _rotation(mesh: TriMesh, dual: _Dual, weight: FloatArray,
              frames: tuple[FloatArray, FloatArray], theta: FloatArray,
              sings: list[tuple[int, str]], dirs: list[tuple[int, float, float]],
              released: set[int]) -> FloatArray:
    """The face rotation ``y``, shape (m,): fixed where a kind or a direction is prescribed,
    harmonic for the weights elsewhere; 0 on pieces without such constraints.

    The fixed values come in groups, continuous within each (a singularity's disk, or one
    direction's face); each group is shifted by a multiple of 2π so that its mean is within π
    of the piece's mean (one global rotation, then the nearest angles): ``y`` jumps by no
    multiple of 2π between neighbouring faces."""
    groups: list[tuple[NDArray[np.int64], FloatArray]] = []
    x = mesh.vertices
    normals = dec.face_normals(mesh)
    where = [v for v, _ in sings]
    for v, kind in sings:
        if kind not in KIND_PHASES:
            continue
        hops = _hops(mesh, [v])
        others = [u for u in where if u != v]
        rings = PHASE_RINGS
        if others:  # half-way to the nearest other singularity at most
            apart = float(_hops(mesh, others)[v])
            if math.isfinite(apart):
                rings = min(rings, max(1, int(apart) // 2))
        faces = np.flatnonzero(hops[mesh.faces].max(axis=1) <= rings)
        # only where the surface is about as flat as at the vertex (further round a thin part
        # the direction from the vertex is no radial direction), and not where it turned large
        n_v = normals[mesh.vertex_faces[v]].sum(axis=0)
        faces = faces[(normals[faces] @ (n_v / np.linalg.norm(n_v)) > PHASE_MIN_COS)
                      & ~np.isin(faces, list(released))]
        if faces.size == 0:
            continue
        radial = x[mesh.faces[faces]].mean(axis=1) - x[v]
        phase = theta[faces] - _angle_in(frames, faces, radial)
        mean = math.atan2(float(np.sin(phase).mean()), float(np.cos(phase).mean()))
        # the model's field on the disk: each face's angle to the radial direction is the kind's
        groups.append((faces, KIND_PHASES[kind] - mean - _wrap(phase - mean)))
    for face, a, _ in dirs:
        groups.append((np.array([face]), np.array([a - float(theta[face])])))
    y = np.zeros(mesh.n_faces)
    if not groups:
        return y
    means = np.array([math.atan2(float(np.sin(vals).mean()), float(np.cos(vals).mean()))
                      for _, vals in groups])
    comp = np.array([int(mesh.face_components[faces[0]]) for faces, _ in groups])
    fixed = np.zeros(mesh.n_faces, dtype=bool)
    for c in np.unique(comp):
        sel = np.flatnonzero(comp == c)
        g = math.atan2(float(np.sin(means[sel]).mean()), float(np.cos(means[sel]).mean()))
        for j in sel:  # a direction's face given after a disk holding it wins
            faces, vals = groups[j]
            centre = float(np.mean(vals))
            y[faces] = vals + (g + float(_wrap(centre - g)) - centre)
            fixed[faces] = True
    m = mesh.n_faces
    w = weight
    L = sp.csr_matrix((np.r_[w, w, -w, -w], (np.r_[dual.f, dual.g, dual.f, dual.g],
                                             np.r_[dual.f, dual.g, dual.g, dual.f])),
                      shape=(m, m))
    fi = np.flatnonzero(~fixed & np.isin(mesh.face_components, np.unique(comp)))
    fx = np.flatnonzero(fixed)
    if fi.size:
        solve, _ = factorize_spd(L[fi][:, fi].tocsc())
        y[fi] = solve(-(L[fi][:, fx] @ y[fx]))
    return y
