"""Maps between shapes: functional maps, their quality, and transport of vector fields (Lemma 2.4).

A vertex map ``T: M → N`` (``p2p[i]``: the vertex of ``N`` that vertex ``i`` of ``M`` maps to)
acts on functions by pull-back, ``T_F g = g ∘ T``; on spectral coefficients that is the
functional map ``C`` (:func:`fmap_from_p2p`).

Transport (:func:`transport`). Lemma 2.4 says ``D_{V_2} = T_F⁻¹ D_{V_1} T_F``: the pushed field
acts on a function ``g`` of ``N`` as ``V_1`` acts on ``g ∘ T``. Solved literally, as a least-squares
fit of the target's basis operators to ``C⁻¹ D_1 C`` (``method="operator"``, the paper's §5.3),
the problem is ill-posed on real maps: products of truncated matrices are accurate only in a small
low-frequency block, where some target fields are nearly invisible (singular values 1e-4 of the
largest on the camel poses), and the fit gives them coefficients of 5–13. The default
(``method="potentials"``) transports what the operator determines without that inversion: the
field's Hodge potentials. With ``V_1 = ∇u + N × ∇v + h``, the operator of ``∇u`` pulled back is the
operator of ``∇(u ∘ T⁻¹)`` for an isometry, so ``u`` and ``v`` are transported as functions
(``C x ≈ u``, a least-squares solve with a small smoothness penalty) and the harmonic part ``h`` by
the operator relation on the target's harmonic fields (``2g`` unknowns, well-posed). For any map,
a field ``∇(g ∘ T)`` goes to ``∇g`` up to the spectral truncation of ``g``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from . import dec
from .fvf import as_face_field, spectral_operator
from .lb_basis import LBBasis
from .mesh import TriMesh, readonly
from .space import FVFSpace

__all__ = [
    "MapQuality",
    "SelfMap",
    "TransportResult",
    "differential_transport",
    "fmap_from_p2p",
    "hodge_potentials",
    "map_quality",
    "potential_field",
    "self_map",
    "transport",
    "transport_function",
]

FloatArray = NDArray[np.float64]

#: Relative weight of the smoothness penalty ``μ Σ (λ_i/λ_K) x_i²`` in :func:`transport_function`.
FUNCTION_TRANSPORT_SMOOTHING = 0.01
#: A map whose pulled-back eigenfunctions have a Rayleigh quotient this many times their
#: eigenvalue (median over the first 20) is flagged as discontinuous (good maps: 0.9–1.6).
MAP_DISTORTION_WARN = 4.0
#: A map reaching fewer distinct target vertices than this fraction of the smaller mesh is
#: flagged as collapsing the shape.
MAP_COVERAGE_WARN = 0.05
#: Tikhonov weight (relative to ``σ_max²``) of the literal operator fit (``method="operator"``).
OPERATOR_FIT_REGULARIZATION = 1e-3


def as_p2p(p2p: ArrayLike, n_source: int, n_target: int, name: str = "correspondence"
           ) -> NDArray[np.int64]:
    """Check a vertex map: one integer index into the target per source vertex."""
    m = np.asarray(p2p)
    if m.ndim != 1 or m.shape[0] != n_source:
        raise ValueError(f"{name} must have one target vertex index per source vertex: shape "
                         f"({n_source},), got {m.shape}.")
    if not np.issubdtype(m.dtype, np.integer):
        raise TypeError(f"{name} must hold integer vertex indices, got dtype {m.dtype}.")
    if m.size and (m.min() < 0 or m.max() >= n_target):
        raise ValueError(f"{name} has indices outside [0, {n_target - 1}] (the target's vertices).")
    return m.astype(np.int64)


def fmap_from_p2p(lb_source: LBBasis, lb_target: LBBasis, p2p: ArrayLike) -> FloatArray:
    """Functional map of a vertex map ``T: M → N`` on spectral coefficients.

    Pull-back ``T_F g = g ∘ T`` takes functions on ``N`` (target) to functions on ``M`` (source).

    Parameters
    ----------
    lb_source, lb_target : LBBasis
        Eigenbases of ``M`` and ``N``.
    p2p : array_like of int, shape (n_M,)
        ``p2p[i]`` is the vertex of ``N`` that vertex ``i`` of ``M`` maps to.

    Returns
    -------
    ndarray, shape (N_f(M), N_f(N))
        ``C = Φ_Mᵀ W_M Φ_N[p2p]``: coefficients on ``N`` → coefficients on ``M``.
    """
    m = as_p2p(p2p, lb_source.evecs.shape[0], lb_target.evecs.shape[0])
    return lb_source.evecs.T @ (lb_source.mass[:, None] * lb_target.evecs[m])


@dataclass(frozen=True)
class MapQuality:
    """How far a vertex map is from a continuous near-isometry.

    Attributes
    ----------
    distortion : float
        Median over the first (up to 20) non-constant target eigenfunctions ``φ_j`` of the
        Rayleigh quotient of ``φ_j ∘ T`` on the source over ``λ_j``: about 1 for a smooth
        near-isometric map (vertex snapping adds up to ~60%), tens or more for a map that tears
        (neighbouring source vertices sent far apart).
    conditioning : float
        Smallest over largest singular value of the functional map's leading block
        (``N_f/3``): near 1 for an isometry; near 0 when part of the target is not reached.
    coverage : float
        Distinct target vertices hit over ``min(n_source, n_target)``: near 1 for a bijection,
        about 0.5 for lion → cat; near 0 for a map that collapses the shape (a constant map has
        distortion 0, so this is what flags it).
    ok : bool
        ``distortion <= MAP_DISTORTION_WARN`` and ``coverage >= MAP_COVERAGE_WARN``.
    """

    distortion: float
    conditioning: float
    coverage: float = 1.0

    @property
    def ok(self) -> bool:
        return self.distortion <= MAP_DISTORTION_WARN and self.coverage >= MAP_COVERAGE_WARN


def map_quality(source: TriMesh, lb_target: LBBasis, p2p: ArrayLike, *,
                fmap: ArrayLike | None = None, n_test: int = 20) -> MapQuality:
    """Measure a vertex map ``T: source → target`` (see :class:`MapQuality`).

    Parameters
    ----------
    source : TriMesh
    lb_target : LBBasis
        Eigenpairs of the target.
    p2p : array_like of int, shape (n_source,)
        Vertex map from source to target.
    fmap : array_like, optional
        Its functional map, if already computed.
    n_test : int, default: 20
        Eigenfunctions used for the distortion.
    """
    m = as_p2p(p2p, source.n_vertices, lb_target.evecs.shape[0])
    L = dec.cotan_laplacian(source)
    w = dec.vertex_areas(source)
    lam = lb_target.evals
    coverage = np.unique(m).size / max(1, min(source.n_vertices, lb_target.evecs.shape[0]))
    idx = np.flatnonzero(lam > 1e-8 * max(float(lam[-1]), np.finfo(float).tiny))[:n_test]
    if idx.size == 0:
        return MapQuality(math.nan, math.nan, coverage)
    F = lb_target.evecs[m][:, idx]
    F = F - (w @ F) / w.sum()
    ratios = np.einsum("ij,ij->j", F, L @ F) / np.maximum(np.einsum("i,ij,ij->j", w, F, F),
                                                         np.finfo(float).tiny) / lam[idx]
    cond = math.nan
    if fmap is not None:
        C = np.asarray(fmap, dtype=np.float64)
        k = max(2, min(C.shape) // 3)
        s = np.linalg.svd(C[:k, :k], compute_uv=False)
        cond = float(s[-1] / s[0]) if s[0] > 0 else 0.0
    return MapQuality(float(np.median(ratios)), cond, float(coverage))


def hodge_potentials(mesh: TriMesh, lb: LBBasis, field: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Potentials ``u, v`` with ``V ≈ ∇u + N × ∇v``, in the LB basis (L2 least squares).

    Parameters
    ----------
    mesh : TriMesh
    lb : LBBasis
    field : array_like, shape (m, 3)
        Per-face field (pointwise).

    Returns
    -------
    u, v : ndarray, shape (N_f,)
        Coefficients on ``lb``'s eigenfunctions (0 on the constants). The remainder
        ``V - ∇u - N × ∇v`` is the harmonic part plus what ``N_f`` functions cannot resolve.
    """
    V = as_face_field(mesh, field)
    Phi = lb.evecs
    AV = (dec.face_areas(mesh)[:, None] * V).ravel()
    ru = Phi.T @ (dec.gradient_matrix(mesh).T @ AV)
    rv = Phi.T @ (dec.gradient_matrix(mesh, rotate=True).T @ AV)
    lam = lb.evals
    k = lb.size
    R = Phi.T @ (dec.rotated_stiffness(mesh) @ Phi)  # ∫⟨∇φ_i, N × ∇φ_j⟩ (0 on closed meshes)
    gram = np.block([[np.diag(lam), R], [R.T, np.diag(lam)]])
    keep = np.tile(lam > 1e-10 * max(float(lam[-1]), np.finfo(float).tiny), 2)
    x = np.zeros(2 * k)
    x[keep] = sla.solve(gram[np.ix_(keep, keep)], np.concatenate([ru, rv])[keep], assume_a="pos")
    return x[:k], x[k:]


def potential_field(mesh: TriMesh, lb: LBBasis, u: ArrayLike, v: ArrayLike) -> FloatArray:
    """``∇u + N × ∇v`` per face, shape (m, 3), for coefficients ``u, v`` on ``lb``.

    Parameters
    ----------
    mesh : TriMesh
    lb : LBBasis
    u, v : array_like, shape (N_f,)
        Spectral coefficients of the two potentials.
    """
    Phi = lb.evecs
    return (dec.gradient(mesh, Phi @ np.asarray(u, float))
            + np.cross(dec.face_normals(mesh), dec.gradient(mesh, Phi @ np.asarray(v, float))))


def transport_function(fmap: ArrayLike, coeffs: ArrayLike, lam_target: ArrayLike, *,
                       smoothing: float = FUNCTION_TRANSPORT_SMOOTHING) -> FloatArray:
    """Coefficients ``x`` on the target with ``x ∘ T ≈ u``: ``min ‖C x - u‖² + μ Σ (λ_i/λ_K) x_i²``.

    The penalty fixes the directions the map does not determine (target regions no source
    vertex maps to, components it misses) to the smoothest solution; ``μ`` is relative to the
    largest eigenvalue, so a function in the low spectrum is transported nearly unchanged.

    Parameters
    ----------
    smoothing : float
        Weight of the smoothness penalty (:data:`FUNCTION_TRANSPORT_SMOOTHING`).
    fmap : ndarray, shape (N_f(M), N_f(N))
        :func:`fmap_from_p2p` (target coefficients → source coefficients).
    coeffs : ndarray, shape (N_f(M),)
    lam_target : ndarray, shape (N_f(N),)
    """
    C = np.asarray(fmap, dtype=np.float64)
    u = np.asarray(coeffs, dtype=np.float64)
    lam = np.asarray(lam_target, dtype=np.float64)
    pen = smoothing * lam / max(float(lam[-1]), np.finfo(float).tiny)
    A = C.T @ C + np.diag(pen + 1e-12 * max(1.0, float(np.trace(C.T @ C)) / lam.size))
    return sla.solve(A, C.T @ u, assume_a="pos")


@dataclass(frozen=True)
class TransportResult:
    """A field pushed from ``M`` to ``N``.

    Attributes
    ----------
    field : ndarray, shape (m_N, 3)
        Per-face, pointwise, tangent to the target's faces.
    coeffs : ndarray, shape (N_D(N),)
        Its L2 projection on the target's vector-field basis.
    residual : float
        ``‖C D_2 - D_1 C‖ / ‖D_1 C‖`` on the leading low-frequency block: how well the result
        satisfies Lemma 2.4 (0 for an isometry resolved exactly by both bases).
    quality : MapQuality
    """

    field: FloatArray
    coeffs: FloatArray
    residual: float
    quality: MapQuality


def _operator_residual(source: FVFSpace, target: FVFSpace, C: FloatArray, D1: FloatArray,
                       V2: FloatArray) -> float:
    k = min(source.product_block(), target.product_block())
    lhs = (D1 @ C)[:k, :k]
    rhs = (C @ spectral_operator(target.mesh, target.lb, V2))[:k, :k]
    n = float(np.linalg.norm(lhs))
    return float(np.linalg.norm(rhs - lhs) / n) if n > 0 else 0.0


def _fit_operators(source: FVFSpace, target: FVFSpace, C: FloatArray, D1: FloatArray,
                   fields: NDArray[np.int64]) -> FloatArray:
    """Coefficients ``b`` of the target fields ``fields`` minimizing ``‖C Σ b_i D_i - D_1 C‖`` on
    the leading block, with a Tikhonov term ``α σ_max² ‖b‖²_G``."""
    k = min(source.product_block(), target.product_block())
    A = np.einsum("kl,dlm->dkm", C[:k], target.ops[fields, :, :k]).reshape(fields.size, -1).T
    rhs = (D1 @ C)[:k, :k].ravel()
    G = target.gram[np.ix_(fields, fields)]
    smax2 = float(np.linalg.norm(A, 2)) ** 2 if A.size else 0.0
    M = A.T @ A + OPERATOR_FIT_REGULARIZATION * smax2 * G
    if not np.any(M):
        return np.zeros(fields.size)
    return sla.solve(M, A.T @ rhs, assume_a="pos")


def transport(source: FVFSpace, target: FVFSpace, field: ArrayLike, p2p: ArrayLike, *,
              method: str = "potentials") -> TransportResult:
    """Push a per-face field from ``source`` (M) to ``target`` (N) by Lemma 2.4.

    Parameters
    ----------
    source, target : FVFSpace
    field : array_like, shape (m_M, 3)
        Per-face field on the source (pointwise; projected on the faces).
    p2p : array_like of int, shape (n_M,)
        Vertex map ``T: M → N`` (for each source vertex, its target vertex).
    method : {"potentials", "operator"}
        See the module docstring. ``"operator"`` is the literal least-squares fit of the target's
        basis operators to ``D_1`` conjugated by the functional map (regularized).

    Returns
    -------
    TransportResult
    """
    V1 = as_face_field(source.mesh, field)
    m = as_p2p(p2p, source.mesh.n_vertices, target.mesh.n_vertices)
    C = fmap_from_p2p(source.lb, target.lb, m)
    D1 = spectral_operator(source.mesh, source.lb, V1)
    if method == "potentials":
        u, v = hodge_potentials(source.mesh, source.lb, V1)
        lam = target.lb.evals
        V2 = potential_field(target.mesh, target.lb, transport_function(C, u, lam),
                             transport_function(C, v, lam))
        nh = target.basis.n_harmonic
        if nh:
            rest = V1 - potential_field(source.mesh, source.lb, u, v)
            harm = np.arange(nh)
            bh = _fit_operators(source, target, C, spectral_operator(source.mesh, source.lb, rest), harm)
            V2 = V2 + target.basis.fields_at(harm).transpose(1, 2, 0) @ bh
        coeffs = target.coefficients(V2)
    elif method == "operator":
        n_low = target.n_low_fields(min(source.product_block(), target.product_block()))
        coeffs = np.zeros(target.n_basis_fields)
        coeffs[:n_low] = _fit_operators(source, target, C, D1, np.arange(n_low))
        V2 = target.field(coeffs)
    else:
        raise ValueError(f"method must be 'potentials' or 'operator', got {method!r}.")
    quality = map_quality(source.mesh, target.lb, m, fmap=C)
    return TransportResult(V2, coeffs, _operator_residual(source, target, C, D1, V2), quality)


def differential_transport(source: TriMesh, target: TriMesh, field: ArrayLike, p2p: ArrayLike, *,
                           min_area_ratio: float = 0.1) -> FloatArray:
    """Transport by the differential of the piecewise-affine map (the paper's Fig. 5 baseline).

    Each source face is mapped affinely onto the triangle spanned by the images of its
    vertices, and the pushed vector ``dT V`` is assigned to the target face whose barycenter is
    nearest to the image triangle's barycenter (averaging when several land on one face), then
    projected on it. A vertex-to-vertex map collapses some faces (two corners on one target
    vertex: on the camel poses about a quarter of them), where ``dT`` is singular: faces whose
    image area is below ``min_area_ratio`` times their own area (scaled by the ratio of the
    two surfaces' areas) push nothing, so every target face gets the differential of faces that
    truly correspond to it. Target faces that receive nothing take the value of the nearest
    face that did.

    Parameters
    ----------
    source, target : TriMesh
    field : array_like, shape (m_M, 3)
        Per-face field on the source (pointwise).
    p2p : array_like of int, shape (n_M,)
        Vertex map from source to target.
    min_area_ratio : float, default: 0.1
        Faces whose image has less than this fraction of their area (collapsed by the map)
        push nothing.

    Returns
    -------
    ndarray, shape (m_N, 3)
    """
    V = as_face_field(source, field)
    m = as_p2p(p2p, source.n_vertices, target.n_vertices)
    if not min_area_ratio >= 0:
        raise ValueError(f"min_area_ratio must be >= 0, got {min_area_ratio}.")
    fs = source.faces
    e1 = source.vertices[fs[:, 1:]] - source.vertices[fs[:, :1]]  # (m, 2, 3)
    G = np.einsum("rix,rjx->rij", e1, e1)
    coef = np.linalg.solve(G, np.einsum("rix,rx->ri", e1, V)[..., None])[..., 0]
    img = target.vertices[m[fs]]  # (m, 3, 3)
    e2 = img[:, 1:] - img[:, :1]
    pushed = np.einsum("ri,rix->rx", coef, e2)
    scale = dec.face_areas(target).sum() / dec.face_areas(source).sum()
    img_area = 0.5 * np.linalg.norm(np.cross(e2[:, 0], e2[:, 1]), axis=1)
    good = img_area > min_area_ratio * scale * dec.face_areas(source)
    if not good.any():
        raise ValueError("the map collapses every face (no image triangle has area); "
                         "check the correspondence.")
    tb = target.vertices[target.faces].mean(axis=1)
    _, near = cKDTree(tb).query(img[good].mean(axis=1))
    acc = np.zeros((target.n_faces, 3))
    np.add.at(acc, near, pushed[good])
    cnt = np.bincount(near, minlength=target.n_faces)
    hit = cnt > 0
    acc[hit] /= cnt[hit, None]
    if (~hit).any():
        _, nn = cKDTree(tb[hit]).query(tb[~hit])
        acc[~hit] = acc[hit][nn]
    return dec.tangent_part(target, acc)[0]


# --------------------------------------------------------------------------------------------
# Self-maps (symmetries)


@dataclass(frozen=True)
class SelfMap:
    """A symmetry of a mesh as a vertex map, its functional map and its quality.

    Attributes
    ----------
    p2p : ndarray, shape (n,)
        ``p2p[i]``: the vertex nearest to the image of vertex ``i``.
    fmap : ndarray, shape (N_f, N_f)
        Functional map (pull-back) on spectral coefficients.
    mean_distance : float
        Mean distance from each image point to its matched vertex, in mean edge lengths
        (0 for an exact symmetry of the mesh, ≲ 0.5 for a good one).
    orthogonality_error : float
        ``‖CᵀC - I‖_F / √N_f`` (0 for an isometry represented exactly in the basis).
    """

    p2p: NDArray[np.int64]
    fmap: FloatArray
    mean_distance: float
    orthogonality_error: float


def _unit_or_point(value: ArrayLike, name: str, *, unit: bool = True) -> FloatArray:
    """A finite 3-vector (normalized when ``unit``), else a clear error."""
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a 3-vector of numbers, got {value!r}.") from None
    if v.shape != (3,) or not np.isfinite(v).all():
        raise ValueError(f"{name} must be a finite 3-vector, got {value!r}.")
    if unit:
        n = float(np.linalg.norm(v))
        if n == 0:
            raise ValueError(f"{name} is the zero vector; give a direction, e.g. [0, 0, 1].")
        v = v / n
    return v


def self_map(mesh: TriMesh, lb: LBBasis, *, reflection_normal: ArrayLike | None = None,
             rotation_axis: ArrayLike | None = None, angle: float = math.pi,
             center: ArrayLike | None = None) -> SelfMap:
    """Functional map of a user-given reflection (plane) or rotation (axis, angle).

    Exactly one of ``reflection_normal`` (the plane's normal) or ``rotation_axis`` must be given;
    both pass through ``center`` (default: the area-weighted centroid). Vertices are matched to
    their mapped positions by nearest neighbour.

    Parameters
    ----------
    mesh : TriMesh
    lb : LBBasis
        Eigenpairs for the functional map.
    reflection_normal : array_like, shape (3,), optional
    rotation_axis : array_like, shape (3,), optional
    angle : float, default: π
    center : array_like, shape (3,), optional
    """
    if (reflection_normal is None) == (rotation_axis is None):
        raise ValueError("give exactly one of reflection_normal or rotation_axis.")
    x = mesh.vertices
    w = dec.vertex_areas(mesh)
    c = (w[:, None] * x).sum(0) / w.sum()
    if center is not None:
        c = _unit_or_point(center, "center", unit=False)
    if reflection_normal is not None:
        n = _unit_or_point(reflection_normal, "reflection_normal")
        y = x - 2.0 * ((x - c) @ n)[:, None] * n
    else:
        assert rotation_axis is not None  # exactly one of the two is given (checked above)
        k = _unit_or_point(rotation_axis, "rotation_axis")
        if isinstance(angle, bool) or not (isinstance(angle, (int, float, np.number))
                                           and math.isfinite(float(angle))):
            raise ValueError(f"angle must be a finite number of radians, got {angle!r}.")
        R = sla.expm(angle * np.cross(np.eye(3), k))
        y = (x - c) @ R.T + c
    dist, p2p = cKDTree(x).query(y)
    C = fmap_from_p2p(lb, lb, p2p)
    ortho = float(np.linalg.norm(C.T @ C - np.eye(lb.size)) / math.sqrt(lb.size))
    return SelfMap(readonly(p2p.astype(np.int64)), readonly(C),
                   float(dist.mean() / mesh.mean_edge_length), ortho)
