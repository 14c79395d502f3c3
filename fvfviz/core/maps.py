"""Maps between shapes: functional maps, their quality, and transport of vector fields (Lemma 2.4).

A vertex map ``T: M → N`` (``p2p[i]``: the vertex of ``N`` that vertex ``i`` of ``M`` maps to)
acts on functions by pull-back, ``T_F g = g ∘ T``; on spectral coefficients that is the
functional map ``C`` (:func:`fmap_from_p2p`).

Transport (:func:`transport`). Lemma 2.4 says ``D_{V_2} = T_F⁻¹ D_{V_1} T_F``: the pushed field
acts on a function ``g`` of ``N`` as ``V_1`` acts on ``g ∘ T``. For a diffeomorphism that is the
push-forward ``dT(V_1)``, isometric or not. The default (``method="pushforward"``,
:func:`pushforward_field`) computes it from the embedded form of the lemma: a tangent field is
``V = (D_V x, D_V y, D_V z)``, so ``dT(V)`` at ``T(p)`` is ``D_V`` of the map's coordinate
functions ``T = (T_x, T_y, T_z)`` at ``p``. ``T`` is low-passed first (affine part exact, the
rest on the source eigenbasis, outliers of the correspondence ignored,
:func:`smooth_map_coordinates`): that smoothing is what keeps the differential of a noisy
vertex map (:func:`differential_transport`) from ringing.

Solved literally, as a least-squares fit of the target's basis operators to ``C⁻¹ D_1 C``
(``method="operator"``, the paper's §5.3), the problem is ill-posed on real maps: products of
truncated matrices are accurate only in a small low-frequency block, where some target fields
are nearly invisible (singular values 1e-4 of the largest on the camel poses), and the fit gives
them coefficients of 5–13. ``method="potentials"`` transports the field's Hodge potentials:
with ``V_1 = ∇u + N × ∇v + h``, the operator of ``∇u`` pulled back is the operator of
``∇(u ∘ T⁻¹)`` for an isometry, so ``u`` and ``v`` are transported as functions (``C x ≈ u``, a
least-squares solve with a small smoothness penalty) and the harmonic part ``h`` by the operator
relation on the target's harmonic fields (``2g`` unknowns, well-posed). It is right for
isometries only (a field ``∇(g ∘ T)`` goes to ``∇g``), and it smooths the input field to ``N_f``
eigenfunctions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from . import dec
from ._types import FloatArray
from .fvf import as_face_field, face_operator, spectral_operator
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
    "pushforward_field",
    "self_map",
    "smooth_map_coordinates",
    "transport",
    "transport_function",
]


#: Relative weight of the smoothness penalty ``μ Σ (λ_i/λ_K) x_i²`` in :func:`transport_function`.
FUNCTION_TRANSPORT_SMOOTHING = 0.01
#: A map whose pulled-back eigenfunctions have a Rayleigh quotient this many times their
#: eigenvalue (median over the first 20) is flagged as discontinuous (good maps: 0.9–1.6).
MAP_DISTORTION_WARN = 4.0
#: A map reaching fewer distinct target vertices than this fraction of the smaller mesh is
#: flagged as collapsing the shape.
MAP_COVERAGE_WARN = 0.05
#: A map whose :attr:`MapQuality.conditioning` is below this is flagged as not reaching (or
#: folding) a part of the target: one low-frequency target function is then seen through the
#: map with a tenth of the norm of another, as an area ratio of 100 between two regions would
#: give. Measured: good maps 0.53–0.80, noisy ones (jitter, 10% outliers) 0.4–0.6, folds and
#: squashed caps 0.002–0.006.
MAP_CONDITIONING_WARN = 0.1
#: Target eigenfunctions whose participation area ``(∫φ²)² / ∫φ⁴`` is below this fraction of
#: the surface live on a negligible piece of it (the camel's 4-face component) and are left out
#: of the conditioning.
MAP_LOCALIZED_AREA = 0.01
#: Tikhonov weight (relative to ``σ_max²``) of the literal operator fit (``method="operator"``).
OPERATOR_FIT_REGULARIZATION = 1e-3
#: Robust low-pass of the map (:func:`smooth_map_coordinates`): at most this many refits.
ROBUST_ITERATIONS = 6
#: A vertex whose image lies farther from the fit than this many robust standard deviations
#: (1.4826 × median distance) is an outlier of the correspondence.
ROBUST_OUTLIER_FACTOR = 5.0
#: ... and farther than this many target edge lengths (a vertex map snaps by about one).
PUSHFORWARD_OUTLIER_EDGES = 3.0
#: Width of the map's smoothing beyond the low-pass, in units of its noise (a vertex map's
#: snapping: about half a target edge). Measured on the camel and spot, twisted and bent, with
#: remeshed targets: 1–2 give |cos| 0.98–0.99 and norms within 3%; 0 (truncation only) 0.97
#: and 5% short; larger widths smooth the map's own detail.
PUSHFORWARD_NOISE_WIDTH = 1.5
#: Transport methods of :func:`transport`.
TRANSPORT_METHODS = ("pushforward", "potentials", "operator")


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
        ``σ_min / σ_max`` of the functional map restricted to the target's first ``N_f/3``
        eigenfunctions (all source rows; eigenfunctions living on a negligible piece of the
        target, below :data:`MAP_LOCALIZED_AREA` of its area, left out): how unevenly the map
        sees the target's low frequencies, ``‖g ∘ T‖ / ‖g‖``. A bijection with local area ratio
        ``J`` gives at least ``√(J_min / J_max)`` (1 for an isometry); near 0 when a part of the
        target is not reached or folded onto another (a half-sphere fold: 0.006). Measured on
        good maps: 0.53–0.80 (camel poses, lion → cat, spot bent and scaled 0.8–1.2, sphere
        remeshed); NaN when no functional map was given.
    coverage : float
        Distinct target vertices hit over ``min(n_source, n_target)``: near 1 for a bijection,
        about 0.5 for lion → cat; near 0 for a map that collapses the shape (a constant map has
        distortion 0, so this is what flags it).
    ok : bool
        ``distortion <= MAP_DISTORTION_WARN``, ``coverage >= MAP_COVERAGE_WARN`` and
        ``conditioning >= MAP_CONDITIONING_WARN`` (or NaN, not measured): see
        :attr:`problem`.
    """

    distortion: float
    conditioning: float
    coverage: float = 1.0

    @property
    def ok(self) -> bool:
        return self.problem is None

    @property
    def problem(self) -> str | None:
        """What is wrong with the map, as a sentence for a warning, or None when it is
        :attr:`ok` (the first failed criterion: coverage, then distortion, then conditioning)."""
        if not self.coverage >= MAP_COVERAGE_WARN:
            return (f"the correspondence collapses the shape: it reaches only {self.coverage:.1%} "
                    "of the target's vertices")
        if not self.distortion <= MAP_DISTORTION_WARN:
            return (f"the correspondence tears the shape: pulled-back eigenfunctions have "
                    f"{self.distortion:.1f}x the Dirichlet energy they have on the target (a "
                    "continuous near-isometric map gives about 1)")
        if self.conditioning < MAP_CONDITIONING_WARN:
            return (f"the correspondence is poorly conditioned (conditioning "
                    f"{self.conditioning:.3g} < {MAP_CONDITIONING_WARN}): some low-frequency "
                    "target functions are barely seen through it, so a part of the target is "
                    "not reached or is folded onto another")
        return None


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
    cond = math.nan if fmap is None else _conditioning(lb_target, fmap)
    return MapQuality(float(np.median(ratios)), cond, float(coverage))


def _conditioning(lb_target: LBBasis, fmap: ArrayLike) -> float:
    """``σ_min / σ_max`` of the functional map on the target's low frequencies (see
    :class:`MapQuality`)."""
    C = np.asarray(fmap, dtype=np.float64)
    if C.ndim != 2 or C.shape[1] != lb_target.size:
        raise ValueError(f"fmap must have one column per target eigenfunction ({lb_target.size}),"
                         f" got shape {C.shape}.")
    w = lb_target.mass
    E = lb_target.evecs
    spread = (w @ E ** 2) ** 2 / np.maximum(w @ E ** 4, np.finfo(float).tiny) / w.sum()
    cols = np.flatnonzero(spread >= MAP_LOCALIZED_AREA)[:max(2, min(C.shape) // 3)]
    if cols.size == 0:
        return math.nan
    s = np.linalg.svd(C[:, cols], compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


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


def _as_lowpass(lowpass: int | str | None, n_functions: int) -> int | None:
    """The low-pass size: ``"auto"`` → all ``n_functions``; ``None`` → no low-pass."""
    if lowpass is None:
        return None
    if isinstance(lowpass, str):
        if lowpass != "auto":
            raise ValueError(f"lowpass must be 'auto', None or a number of eigenfunctions, got "
                             f"{lowpass!r}.")
        return n_functions
    if isinstance(lowpass, bool) or not isinstance(lowpass, (int, np.integer)):
        raise TypeError(f"lowpass must be 'auto', None or an int, got {type(lowpass).__name__}.")
    if not 1 <= int(lowpass) <= n_functions:
        raise ValueError(f"lowpass must be in 1..{n_functions} (the source basis' eigenfunctions),"
                         f" got {lowpass}; use None for no low-pass.")
    return int(lowpass)


def smooth_map_coordinates(mesh: TriMesh, lb: LBBasis, points: ArrayLike, *,
                           lowpass: int | str | None = "auto", outlier_floor: float = 0.0,
                           length_ratio: float = 1.0) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The map's coordinate functions ``T = (T_x, T_y, T_z)`` on the source, low-passed.

    ``T`` is fitted, in the ``W``-weighted L2 sense, as

    1. its best affine part ``A x + b``, kept exactly (rigid motions and anisotropic scalings
       are not truncated);
    2. plus the non-affine remainder on the first ``k = lowpass`` eigenfunctions of ``lb``,
       kept exactly;
    3. plus what is left, filtered by ``(W + t L)⁻¹ W`` (the spectral filter ``1 / (1 + t λ)``
       on the eigenfunctions beyond ``k``), with the width ``√t`` = :data:`PUSHFORWARD_NOISE_WIDTH`
       × the map's noise ``σ`` (``1.4826 ×`` the median distance of ``T`` from steps 1–2; the
       snapping of a vertex map gives about half an edge), measured in source lengths
       (``/ length_ratio``). So a clean map loses no detail beyond ``k`` and a noisy one is
       smoothed over more source edges, as its noise requires.

    The fit is robust: vertices whose image lies farther from steps 1–2 than
    ``max(ROBUST_OUTLIER_FACTOR × σ, outlier_floor)`` (outliers of the correspondence) get
    weight 0 and the fit is redone, :data:`ROBUST_ITERATIONS` times at most (step 3 fills them
    in smoothly); with no outlier it is the plain ``W``-orthogonal projection.

    Parameters
    ----------
    mesh : TriMesh
        The source ``M``.
    lb : LBBasis
        Its eigenbasis.
    points : array_like, shape (n_M, 3)
        ``T(x_i)`` per source vertex (e.g. the target's vertices ``y[p2p]``).
    lowpass : "auto", int or None, default: "auto"
        Eigenfunctions ``k`` kept exactly for the non-affine part (``"auto"``: all of ``lb``);
        ``None`` returns ``points`` unchanged (no low-pass, no outlier test).
    outlier_floor : float, default: 0.0
        Distance (units of ``points``) below which no vertex is an outlier (e.g. a few target
        edge lengths, the snapping error of a vertex map).
    length_ratio : float, default: 1.0
        Target lengths per source length (e.g. ``√(area_N / area_M)``), to measure the filter
        width on the source.

    Returns
    -------
    smoothed : ndarray, shape (n_M, 3)
        Pointwise vertex values of the smoothed map.
    inlier : ndarray of bool, shape (n_M,)
        Vertices used by the fit.
    """
    Y = np.asarray(points, dtype=np.float64)
    n = mesh.n_vertices
    if Y.shape != (n, 3) or not np.isfinite(Y).all():
        raise ValueError(f"points must be finite, shape ({n}, 3), got {Y.shape}.")
    if lb.evecs.shape[0] != n:
        raise ValueError(f"lb has {lb.evecs.shape[0]} vertex values per eigenfunction but the mesh "
                         f"has {n} vertices; pass the source mesh's own eigenbasis.")
    if not (math.isfinite(length_ratio) and length_ratio > 0):
        raise ValueError(f"length_ratio must be a positive number, got {length_ratio}.")
    k = _as_lowpass(lowpass, lb.size)
    inlier = np.ones(n, dtype=bool)
    if k is None:
        return Y.copy(), inlier
    X = mesh.vertices - mesh.vertices.mean(axis=0)
    Xh = np.column_stack([X, np.ones(n)])
    Phi = lb.evecs[:, :k]
    w = lb.mass
    fit, sigma = Y, 0.0
    for _ in range(ROBUST_ITERATIONS):
        ww = w * inlier
        A = np.linalg.lstsq(np.sqrt(ww)[:, None] * Xh, np.sqrt(ww)[:, None] * Y, rcond=None)[0]
        G = Phi.T @ (ww[:, None] * Phi)
        ridge = 1e-10 * max(1.0, float(np.trace(G)) / k)
        c = sla.solve(G + ridge * np.eye(k), Phi.T @ (ww[:, None] * (Y - Xh @ A)),
                      assume_a="pos")
        fit = Xh @ A + Phi @ c
        e = np.linalg.norm(Y - fit, axis=1)
        sigma = 1.4826 * float(np.median(e[inlier]))
        new = e <= max(ROBUST_OUTLIER_FACTOR * sigma, outlier_floor)
        if np.array_equal(new, inlier) or new.sum() < max(4, n // 2):
            break
        inlier = new
    t = (PUSHFORWARD_NOISE_WIDTH * sigma / length_ratio) ** 2
    if t > 0:
        ww = w * inlier
        # the 1e-9 W keeps the system definite where a whole component is outliers
        K = (sp.diags(ww + 1e-9 * w) + t * dec.cotan_laplacian(mesh)).tocsc()
        fit = fit + spla.splu(K).solve(ww[:, None] * (Y - fit))
    return fit, inlier


def _faces_to_target(target: TriMesh, points: FloatArray, vectors: FloatArray,
                     weights: FloatArray) -> FloatArray:
    """Per-face vectors located at ``points`` (image barycenters) → per target face, pointwise.

    Each vector goes to the target face with the nearest barycenter (a ``weights``-weighted
    mean where several land on one face); a face that receives none takes the vector whose
    point is nearest to its barycenter. Exact for a bijection of faces (same connectivity).
    """
    tb = target.vertices[target.faces].mean(axis=1)
    _, near = cKDTree(tb).query(points)
    acc = np.zeros((target.n_faces, 3))
    np.add.at(acc, near, weights[:, None] * vectors)
    wsum = np.bincount(near, weights=weights, minlength=target.n_faces)
    hit = wsum > 0
    acc[hit] /= wsum[hit, None]
    if (~hit).any():
        _, nn = cKDTree(points).query(tb[~hit])
        acc[~hit] = vectors[nn]
    return dec.tangent_part(target, acc)[0]


def pushforward_field(source: TriMesh, lb_source: LBBasis, target: TriMesh, field: ArrayLike,
                      p2p: ArrayLike, *, lowpass: int | str | None = "auto") -> FloatArray:
    """The push-forward ``dT(V)`` by Lemma 2.4 applied to the map's coordinate functions.

    The embedded field is ``V = (D_V x, D_V y, D_V z)``; so ``dT(V) = D_V T`` with
    ``T = (T_x, T_y, T_z)`` the map's coordinate functions on the source, read at ``T(p)``.
    Steps: ``T`` (the target position of every source vertex) is low-passed by
    :func:`smooth_map_coordinates` (affine part exact, remainder on ``lowpass`` source
    eigenfunctions, beyond them smoothed as widely as the map is noisy, outliers of the
    correspondence ignored); ``D^F_V T`` (Eq. 11, per source face: the hat operator before its
    average to vertices) is the differential of the smoothed piecewise-linear map applied to
    ``V``, a vector at the face's image ``T(c_r)``; each target face takes the
    (source-area-weighted) mean of the vectors landing nearest to it (or the nearest one if none
    lands on it) and its tangent part. With ``lowpass=None`` and the same connectivity this is
    the exact differential of the piecewise-linear map.

    Notes
    -----
    Choices measured on the camel and spot, bent and twisted, remeshed targets: per face rather
    than per vertex (averaging ``D^F_V T`` to vertices, i.e. the hat operator ``D_V``, shrinks
    fields that turn around thin parts: norm 0.93); moved to the target pointwise through the
    smoothed map rather than as three functions through the functional map (their low-pass on
    ``N_f`` eigenfunctions shrank the norm to 0.78 on the camel's legs). The input field is
    pushed as given: noise it carries is pushed too. A field ``∇(g ∘ T)`` sampled through the
    vertex map itself carries the map's snapping: on an exact isometry (the camel and its
    remeshing, closest-vertex map) such fields are 19–42% longer than ``∇g``, and so is their
    exact push-forward (16–32%; this function: 33–54%), while ``method="potentials"``, which
    transports ``g ∘ T`` back through the functional map of the same map, undoes the snapping
    (within 8%). For fields given on the source the push-forward is the better of the two on
    that isometry (``|cos|`` 0.982–0.990, norm within 2.5%, against 0.930–0.957 and 10%). Measured
    and rejected as remedies: the rotation part of the polar decomposition of the smoothed map's
    Jacobian alone, or with its stretch averaged over patches 6 edges wide (camel poses: min
    ``|cos|`` 0.89, ratio up to 1.63–1.68: the input's own inflation stays); debiasing ``JᵀJ`` by
    the map's variance (snapping noise is correlated between neighbours, so the independent-noise
    bias overcorrects: patch stretch 0.5–1.1 rms on the camel poses against 0.16 raw); the
    potentials with the patch-averaged metric of the smoothed map applied (``J Jᵀ ∇ũ + det J
    N × ∇ṽ``: camel poses min ``|cos|`` 0.934, ratio up to 1.20; analytic maps 0.86–0.99); choosing
    ``potentials`` by an isometry test (the camel poses' map reads a patch stretch of 0.075 rms,
    as the analytic twist of the same camel does, and stretches surface distances by 8 ± 8%).

    Parameters
    ----------
    source, target : TriMesh
    lb_source : LBBasis
        Eigenbasis of the source (the low-pass).
    field : array_like, shape (m_M, 3)
        Per-face field on the source (pointwise).
    p2p : array_like of int, shape (n_M,)
        Vertex map ``T: M → N``.
    lowpass : "auto", int or None, default: "auto"
        See :func:`smooth_map_coordinates`.

    Returns
    -------
    ndarray, shape (m_N, 3)
        Per target face, pointwise, tangent.
    """
    V = as_face_field(source, field)
    m = as_p2p(p2p, source.n_vertices, target.n_vertices)
    floor = PUSHFORWARD_OUTLIER_EDGES * target.mean_edge_length
    ratio = math.sqrt(dec.face_areas(target).sum() / dec.face_areas(source).sum())
    Y, _ = smooth_map_coordinates(source, lb_source, target.vertices[m], lowpass=lowpass,
                                  outlier_floor=floor, length_ratio=ratio)
    pushed = face_operator(source, V) @ Y  # (m_M, 3): row r is dT̃(V_r)
    img = Y[source.faces].mean(axis=1)
    return _faces_to_target(target, img, pushed, dec.face_areas(source))


def transport(source: FVFSpace, target: FVFSpace, field: ArrayLike, p2p: ArrayLike, *,
              method: str = "pushforward", lowpass: int | str | None = "auto"
              ) -> TransportResult:
    """Push a per-face field from ``source`` (M) to ``target`` (N) by Lemma 2.4.

    Parameters
    ----------
    source, target : FVFSpace
    field : array_like, shape (m_M, 3)
        Per-face field on the source (pointwise; projected on the faces).
    p2p : array_like of int, shape (n_M,)
        Vertex map ``T: M → N`` (for each source vertex, its target vertex).
    method : {"pushforward", "potentials", "operator"}
        ``"pushforward"`` (default): the push-forward ``dT(V)`` for any smooth map, isometric or
        not, as ``D_V`` of the map's low-passed coordinate functions (:func:`pushforward_field`).
        ``"potentials"``: the field's Hodge potentials transported as functions (exact in the
        limit for isometries only: a field ``∇(g ∘ T)`` goes to ``∇g``; it also smooths the
        input field to ``N_f`` eigenfunctions): the one for fields sampled through the map itself
        on a near-isometry, whose snapping it undoes (see :func:`pushforward_field`'s Notes).
        ``"operator"``: the literal least-squares fit of
        the target's basis operators to ``D_1`` conjugated by the functional map (regularized).
        See the module docstring.
    lowpass : "auto", int or None, default: "auto"
        ``"pushforward"`` only: eigenfunctions of the source kept exactly in the map's
        coordinate functions (``"auto"``: all ``N_f``; beyond them a smoothing as wide as the
        map's noise); ``None``: the map's own piecewise-linear coordinates (no smoothing: the
        exact differential of the piecewise-linear map). See :func:`smooth_map_coordinates`.

    Returns
    -------
    TransportResult
        Its ``quality`` says whether the map can be trusted (:attr:`MapQuality.ok`,
        :attr:`MapQuality.problem`); front ends warn when it is not.
    """
    if method not in TRANSPORT_METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, TRANSPORT_METHODS))}, got "
                         f"{method!r}.")
    if method == "pushforward":
        _as_lowpass(lowpass, source.lb.size)
    elif lowpass != "auto":
        raise ValueError(f"lowpass applies to method='pushforward' only, not {method!r}; leave it "
                         "at its default.")
    V1 = as_face_field(source.mesh, field)
    m = as_p2p(p2p, source.mesh.n_vertices, target.mesh.n_vertices)
    C = fmap_from_p2p(source.lb, target.lb, m)
    D1 = spectral_operator(source.mesh, source.lb, V1)
    if method == "pushforward":
        V2 = pushforward_field(source.mesh, source.lb, target.mesh, V1, m, lowpass=lowpass)
        coeffs = target.coefficients(V2)
    elif method == "potentials":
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
    else:  # "operator"
        n_low = target.n_low_fields(min(source.product_block(), target.product_block()))
        coeffs = np.zeros(target.n_basis_fields)
        coeffs[:n_low] = _fit_operators(source, target, C, D1, np.arange(n_low))
        V2 = target.field(coeffs)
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
