"""Mesh repair (numpy only): make real-world triangle meshes acceptable to :func:`validate_mesh`.

Steps, in order, each counted in the :class:`RepairReport`:

1. merge vertices closer than ``merge_tolerance`` × bounding-box diagonal (texture seams);
2. drop faces with a repeated vertex and faces of (near) zero area;
3. drop duplicated faces (same three vertices), keeping the first;
4. non-manifold edges: where sheets touch along an edge (its faces pair up into consistently
   oriented sheets), cut them apart by duplicating the edge's vertices; otherwise drop faces
   beyond two per edge (the smallest ones go first);
5. orient faces consistently per component (outwards for closed components);
6. split non-manifold ("bow-tie") vertices: one copy per fan of faces;
7. drop unreferenced vertices.

The maps in the report lead back to the input: ``vertex_to_input[v]`` is the input vertex a
repaired vertex came from, ``input_to_vertex[i]`` the repaired vertex of input vertex ``i`` (-1 if
dropped; the first copy of a split vertex) and ``face_to_input[f]`` the input face of a repaired
face.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray
from scipy.sparse.csgraph import breadth_first_order, connected_components
from scipy.spatial import cKDTree

from ._types import FloatArray, IntArray
from .mesh import DEGENERATE_AREA_RTOL, corner_fans, edge_keys, unique_rows

__all__ = ["RepairReport", "repair_mesh"]


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair_mesh` changed."""

    merged_vertices: int = 0
    degenerate_faces: int = 0
    duplicate_faces: int = 0
    nonmanifold_edge_faces: int = 0
    flipped_faces: int = 0
    split_vertices: int = 0
    unreferenced_vertices: int = 0
    vertex_to_input: IntArray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)
    input_to_vertex: IntArray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)
    face_to_input: IntArray = field(default_factory=lambda: np.zeros(0, np.int64), repr=False)

    @property
    def changed(self) -> bool:
        return any(self.counts().values())

    def counts(self) -> dict[str, int]:
        """How many items each step changed, by step name (a new dict)."""
        return {k: int(getattr(self, k)) for k in (
            "merged_vertices", "degenerate_faces", "duplicate_faces", "nonmanifold_edge_faces",
            "flipped_faces", "split_vertices", "unreferenced_vertices")}

    def summary(self) -> str:
        """One line naming the steps that changed something (``"no changes"`` otherwise)."""
        parts = [f"{v} {k.replace('_', ' ')}" for k, v in self.counts().items() if v]
        return "no changes" if not parts else ", ".join(parts)


def _drop_nonmanifold_edge_faces(v: FloatArray, f: IntArray) -> NDArray[np.bool_]:
    """Mask of faces to keep so that no edge has more than two faces (small faces go first)."""
    keep = np.ones(f.shape[0], dtype=bool)
    area = np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1)
    while True:
        inv, _, _ = edge_keys(f[keep])
        counts = np.bincount(inv)
        if counts.max(initial=0) <= 2:
            return keep
        idx = np.flatnonzero(keep)
        bad_face_local = np.unique(np.flatnonzero(counts[inv] > 2) // 3)
        # drop the smallest face touching a non-manifold edge, then re-check
        worst = idx[bad_face_local[np.argmin(area[idx[bad_face_local]])]]
        keep[worst] = False


def _orient(v: FloatArray, f: IntArray) -> tuple[IntArray, int]:
    """Flip faces so that neighbours agree; closed components get outward normals."""
    m = f.shape[0]
    inv, sgn, _ = edge_keys(f)
    order = np.argsort(inv, kind="stable")
    ks = inv[order]
    pair = np.flatnonzero(ks[1:] == ks[:-1])
    fa, fb = order[pair] // 3, order[pair + 1] // 3
    same = (sgn[order[pair]] == sgn[order[pair + 1]]).astype(np.int64)  # 1: inconsistent
    g = sp.coo_matrix((np.ones(fa.size), (fa, fb)), shape=(m, m)).tocsr()
    g = g + g.T
    s_mat = sp.coo_matrix((same + 1, (fa, fb)), shape=(m, m)).tocsr()
    s_mat = s_mat + s_mat.T
    n_comp, labels = connected_components(g, directed=False)
    flip = np.zeros(m, dtype=np.int64)
    for c in range(n_comp):
        root = int(np.flatnonzero(labels == c)[0])
        nodes, pred = breadth_first_order(g, root, directed=False, return_predecessors=True)
        for node in nodes[1:]:
            p = pred[node]
            flip[node] = flip[p] ^ (int(s_mat[p, node]) - 1)
    bad = (flip[fa] ^ flip[fb]) != same
    if bad.any():
        raise ValueError("the surface is not orientable (e.g. a Moebius strip); tangent vector "
                         "fields need an orientable surface.")
    out = f.copy()
    out[flip == 1] = out[flip == 1][:, [0, 2, 1]]
    # closed components: outward (positive signed volume); flipping a face keeps its edges, so
    # the faces on a boundary edge come from the keys computed above
    boundary_face = np.zeros(m, dtype=bool)
    boundary_face[np.flatnonzero(np.bincount(inv)[inv] == 1) // 3] = True
    x0, x1, x2 = v[out[:, 0]], v[out[:, 1]], v[out[:, 2]]
    vol = np.einsum("ij,ij->i", x0, np.cross(x1, x2))
    for c in range(n_comp):
        sel = labels == c
        if not boundary_face[sel].any() and vol[sel].sum() < 0:
            out[sel] = out[sel][:, [0, 2, 1]]
            flip[sel] ^= 1
    return out, int(flip.sum())


def pair_nonmanifold_edges(v: FloatArray, f: IntArray) -> dict[tuple[int, int], list[tuple[int, int]]]:
    """Pair the faces of each non-manifold edge into manifold pairs, where that is possible.

    Sheets that touch along an edge give it 2k faces, k traversing it each way. Around the edge,
    faces are sorted by angle and each is paired with its neighbour of opposite direction, so
    every pair is a consistently oriented, locally manifold sheet. Edges with an unbalanced or
    odd set of faces are left out (they fall back to dropping faces).
    """
    inv, sgn, uniq = edge_keys(f)
    counts = np.bincount(inv)
    out: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for e in np.flatnonzero(counts > 2):
        locs = np.flatnonzero(inv == e)
        faces, dirs = locs // 3, sgn[locs]
        if faces.size % 2 or dirs.sum() != 0:
            continue
        i, j = (int(x) for x in uniq[e])
        axis = v[j] - v[i]
        axis /= np.linalg.norm(axis)
        ref = np.cross(axis, [1.0, 0.0, 0.0])
        if np.linalg.norm(ref) < 1e-6:
            ref = np.cross(axis, [0.0, 1.0, 0.0])
        ref /= np.linalg.norm(ref)
        ref2 = np.cross(axis, ref)
        ang = []
        for r in faces:
            k = int(f[r][(f[r] != i) & (f[r] != j)][0])
            d = v[k] - v[i]
            ang.append(np.arctan2(d @ ref2, d @ ref))
        order = np.argsort(ang, kind="stable")
        fs, ds = faces[order], dirs[order]
        # pair neighbours around the edge, starting where the direction alternates
        start = 0 if ds[0] != ds[1] else 1
        rolled_f, rolled_d = np.roll(fs, -start), np.roll(ds, -start)
        if np.any(rolled_d[0::2] == rolled_d[1::2]):
            continue  # orientations do not alternate around the edge: leave it
        out[(i, j)] = [(int(a), int(b)) for a, b in zip(rolled_f[0::2], rolled_f[1::2], strict=True)]
    return out


def split_bowties(f: IntArray, n: int,
                   edge_pairs: dict[tuple[int, int], list[tuple[int, int]]] | None = None
                   ) -> tuple[IntArray, IntArray, int]:
    """Duplicate every vertex shared by more than one fan. Returns new faces, the original
    vertex of each new vertex, and the number of copies added.

    Corners at a vertex belong to one fan when their faces share an edge through it; across a
    non-manifold edge listed in ``edge_pairs`` only the paired faces count as sharing it, which
    cuts the sheets apart there.
    """
    corner_v = f.ravel()
    fan = corner_fans(f, n, edge_pairs)
    # (vertex, fan) pairs sorted by vertex then fan; the first fan of a vertex keeps its index
    pairs, _, which, _ = unique_rows(np.stack([corner_v, fan], 1))
    first_of_vertex = np.r_[True, pairs[1:, 0] != pairs[:-1, 0]]
    new_id = np.where(first_of_vertex, pairs[:, 0], -1)
    extra = np.flatnonzero(~first_of_vertex)
    new_id[extra] = n + np.arange(extra.size)
    new_corner = new_id[which.reshape(-1)]
    origin = np.concatenate([np.arange(n), pairs[extra, 0]]).astype(np.int64)
    return new_corner.reshape(-1, 3).astype(np.int64), origin, int(extra.size)


def repair_mesh(vertices: ArrayLike, faces: ArrayLike, *, merge_tolerance: float = 1e-9,
                orient: bool = True, split_nonmanifold: bool = True
                ) -> tuple[FloatArray, IntArray, RepairReport]:
    """Repair a triangle mesh; see the module docstring for the steps.

    Parameters
    ----------
    vertices : array_like, shape (n, 3)
    faces : array_like, shape (m, 3)
    merge_tolerance : float
        Vertices closer than this fraction of the bounding-box diagonal are merged (0: exact
        duplicates only).
    orient, split_nonmanifold : bool
        Run steps 5 and 6.

    Returns
    -------
    vertices : ndarray, shape (n', 3)
    faces : ndarray, shape (m', 3)
    report : RepairReport
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"repair_mesh needs vertices (n, 3) and triangles (m, 3), got {v.shape} "
                         f"and {f.shape}.")
    if not np.isfinite(v).all():
        raise ValueError("vertices with NaN or inf cannot be repaired; remove them first.")
    f = f.astype(np.int64)
    if f.size and (f.min() < 0 or f.max() >= v.shape[0]):
        raise ValueError("faces index vertices that do not exist; fix the indices first.")
    n0 = v.shape[0]
    face_ids = np.arange(f.shape[0], dtype=np.int64)
    # 1. merge close vertices: every pair closer than the tolerance (a KD-tree query), joined
    # transitively; each group keeps its first vertex, groups in order of first appearance (a
    # clean mesh keeps its numbering)
    diag = float(np.linalg.norm(v.max(0) - v.min(0))) if n0 else 0.0
    tol = merge_tolerance * diag
    pairs = cKDTree(v).query_pairs(tol, output_type="ndarray") if n0 else np.zeros((0, 2), int)
    graph = sp.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n0, n0))
    n_groups, label = connected_components(graph, directed=False)
    first = np.full(n_groups, n0, dtype=np.int64)
    np.minimum.at(first, label, np.arange(n0))
    appear = np.argsort(first, kind="stable")
    rank = np.empty_like(appear)
    rank[appear] = np.arange(n_groups)
    inv, first = rank[label], first[appear]
    merged = n0 - first.size
    vm = v[first]
    fm = inv[f]
    origin = first.astype(np.int64)
    # 2. degenerate faces
    rep = (fm[:, 0] == fm[:, 1]) | (fm[:, 1] == fm[:, 2]) | (fm[:, 2] == fm[:, 0])
    area2 = np.linalg.norm(np.cross(vm[fm[:, 1]] - vm[fm[:, 0]], vm[fm[:, 2]] - vm[fm[:, 0]]), axis=1)
    thin = area2 <= DEGENERATE_AREA_RTOL * max(diag, np.finfo(float).tiny) ** 2
    bad = rep | thin
    fm, face_ids = fm[~bad], face_ids[~bad]
    # 3. duplicate faces
    keep_first = unique_rows(np.sort(fm, axis=1))[1]
    keep_first.sort()
    n_dup = fm.shape[0] - keep_first.size
    fm, face_ids = fm[keep_first], face_ids[keep_first]
    # 4. non-manifold edges: cut touching sheets apart where the faces pair up, else drop faces
    split = 0
    edge_pairs = pair_nonmanifold_edges(vm, fm) if (split_nonmanifold and fm.size) else {}
    if edge_pairs:
        fm, vorig, split = split_bowties(fm, vm.shape[0], edge_pairs)
        vm = vm[vorig]
        origin = origin[vorig]
    keep = _drop_nonmanifold_edge_faces(vm, fm) if fm.size else np.ones(0, bool)
    n_nm = int((~keep).sum())
    fm, face_ids = fm[keep], face_ids[keep]
    # 5. orientation
    flipped = 0
    if orient and fm.size:
        fm, flipped = _orient(vm, fm)
    # 6. bow-tie vertices
    if split_nonmanifold and fm.size:
        fm, vorig, n_bow = split_bowties(fm, vm.shape[0])
        vm = vm[vorig]
        origin = origin[vorig]
        split += n_bow
    # 7. unreferenced vertices
    used = np.zeros(vm.shape[0], dtype=bool)
    used[fm.ravel()] = True
    remap = np.full(vm.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(int(used.sum()))
    report = RepairReport(
        merged_vertices=int(merged), degenerate_faces=int(bad.sum()), duplicate_faces=int(n_dup),
        nonmanifold_edge_faces=n_nm, flipped_faces=int(flipped), split_vertices=int(split),
        unreferenced_vertices=int((~used).sum()),
        vertex_to_input=origin[used], input_to_vertex=remap[inv], face_to_input=face_ids)
    return vm[used], remap[fm], report
