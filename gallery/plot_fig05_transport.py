"""
Transporting a field between shapes with a functional map (paper Fig. 5)
========================================================================

Given a map T: M → N, a field V1 on M is pushed to N by Lemma 2.4: ``D_V2 = T_F⁻¹ D_V1 T_F``,
the operator that acts on a function g of N as V1 acts on g ∘ T. The filters' default,
``method="pushforward"``, solves it as the push-forward ``dT(V1)`` for any smooth map: ``D_V1``
applied to the map's coordinate functions, low-passed in M's eigenbasis, which removes the
map's noise (see :mod:`fvfviz.core.maps`). The pushed differential of the piecewise-affine
vertex map (``method="differential"``) is the paper's local baseline. ``method="potentials"``
(the field's Hodge potentials moved as functions, right for near-isometries only) is measured
too. As in the paper, the fields are drawn with line integral convolution (LIC).

Shapes: M is spot (shipped, CC0), N a smooth, strongly **non-isometric** deformation of it,
``T = bend ∘ stretch``: ``stretch(x, y, z) = (x (1 + 0.4 y), y + 0.15 sin 3z, 1.2 z + 0.1 y²)``
(the top widened, the back waved, the body lengthened), then the body axis bent sideways about
a vertical line at distance 0.9 (the head turns by 50°, the rump by 85°), same vertex list. The
transport only gets a **noisy** map: each vertex goes to a random vertex of N within 3 mean
edge lengths of its exact image (mean displacement 2 edge lengths), as a real matcher would
return.

The field is rich enough to ring: ``V1 = N × ∇f + 0.3 ∇g`` with ``f`` ten Gaussian bumps of
alternating sign (width 0.15, spot is 1.7 long: ten vortices turning either way, with saddles
between) and ``g = sin 4z cos 3x`` (sources and sinks), 0.3 of the rotational part's largest
value.

Ground truth without fvfviz's transport: the exact push-forward by the analytic Jacobian,
``J V1`` at each face's centroid, projected on N's face.

Result (L2 cosine with the truth, norm ratio, relative L2 error): the functional push-forward
(``N_f = 80`` eigenfunctions low-pass the map) 0.97, 0.93, 0.25; with the default ``N_f = 200``
0.93, 0.98, 0.37 (more of the map's noise passes); the differential 0.39, 2.65, 2.4 (the noisy
map's triangles fold and stretch: the ringing fills the panel); the potentials transport 0.76,
0.98, 0.68 (the map is not an isometry); the field left untransported (V1 at the same face,
projected on N: the identity map) 0.87, 0.80, 0.50. Two other draws of the map's noise give the
push-forward 0.97 and 0.965 (errors 0.245, 0.262), the differential 0.40 (both). With the
exact map the differential is exact (cosine 1.000, error 0.009): the functional transport's
advantage is that it does not carry the map's noise. fvfviz says so: the noisy map raises a
``TransportQualityWarning`` (pulled-back eigenfunctions with 11.5× their Dirichlet energy),
the situation this figure is about, so the script silences it.

Figure: LIC multiplied into the colour of ``|V|``; one colour range for the four panels, the
truth's (its area-weighted 2-98% range, 0.23..5.8, log scale), with norms above it in red: 30%
of N's area for the differential (its ringing), 1.7% for the functional transport.

Claims checked (``check``; a sign-flipped, random or untransported field fails it,
``tests/test_gallery_claims.py``): the functional transport is within ``cos ≥ 0.9`` (L2 cosine;
a sign error would give ≤ -0.9) and 20% in L2 norm of the truth, and its L2 error is below 0.6×
the untransported field's (the identity map); the differential baseline is farther from the
truth both in direction and in norm. A sanity check, not a claim: the analytic
Jacobian matches a finite difference of T.
"""

# %%
import warnings

import numpy as np
import pyvista as pv
from scipy.spatial import cKDTree

import fvfviz
from fvfviz import datasets
from fvfviz.core import trace

JITTER, WIDTH, N_BUMPS = 3.0, 0.15, 10  # map noise (mean edge lengths); the field's vortices
N_F = 80  # eigenfunctions that low-pass the map (the deformation is smooth)
OUT_OF_RANGE = "#e31a1c"  # norms above the truth's colour range: a red no viridis entry is near


def stretch(p: np.ndarray) -> np.ndarray:
    """Points (n, 3) -> (n, 3): ``(x (1 + 0.4 y), y + 0.15 sin 3z, 1.2 z + 0.1 y²)``."""
    x, y, z = p.T
    return np.c_[x * (1 + 0.4 * y), y + 0.15 * np.sin(3 * z), 1.2 * z + 0.1 * y * y]


def bend(p: np.ndarray, radius: float = 0.9) -> np.ndarray:
    """Points (n, 3) -> (n, 3): the z axis bent in the x-z plane about the line
    ``x = radius, z = 0`` (lengths along z kept at x = 0)."""
    x, y, z = p.T
    r, th = radius - x, z / radius
    return np.c_[radius - r * np.cos(th), y, r * np.sin(th)]


def deform(p: np.ndarray) -> np.ndarray:
    """The map T = bend ∘ stretch, points (n, 3) -> (n, 3)."""
    return bend(stretch(p))


def jacobian(p: np.ndarray, radius: float = 0.9) -> np.ndarray:
    """The analytic differential dT = d(bend) · d(stretch) of :func:`deform` at points (n, 3):
    (n, 3, 3)."""
    x, y, z = p.T
    S = np.zeros((len(p), 3, 3))
    S[:, 0, 0], S[:, 0, 1] = 1 + 0.4 * y, 0.4 * x
    S[:, 1, 1], S[:, 1, 2] = 1.0, 0.45 * np.cos(3 * z)
    S[:, 2, 1], S[:, 2, 2] = 0.2 * y, 1.2
    xs, _, zs = stretch(p).T
    r, th = radius - xs, zs / radius
    B = np.zeros((len(p), 3, 3))
    B[:, 0, 0], B[:, 0, 2] = np.cos(th), r * np.sin(th) / radius
    B[:, 1, 1] = 1.0
    B[:, 2, 0], B[:, 2, 2] = -np.sin(th), r * np.cos(th) / radius
    return B @ S


def push(J: np.ndarray, normals: np.ndarray, V: np.ndarray) -> np.ndarray:
    """The exact push-forward of per-face vectors ``V`` (m, 3) by ``J`` (m, 3, 3) at the faces'
    centroids, projected on the target faces (unit ``normals``, (m, 3))."""
    W = np.einsum("fij,fj->fi", J, V)
    return W - np.einsum("ij,ij->i", W, normals)[:, None] * normals


def cosine_and_ratio(a: np.ndarray, V, W) -> tuple[float, float]:
    """L2 cosine <V, W> / (|V| |W|) and |V| / |W| over the surface (face areas ``a``)."""
    vw, vv, ww = (float((a * np.einsum("ij,ij->i", p, q)).sum()) for p, q in
                  ((V, W), (V, V), (W, W)))
    return vw / np.sqrt(vv * ww), np.sqrt(vv / ww)


def relative_error(a: np.ndarray, V, W) -> float:
    """``|V - W| / |W|`` in L2 over the surface (face areas ``a``)."""
    return float(np.sqrt((a * ((V - W) ** 2).sum(1)).sum() / (a * (W ** 2).sum(1)).sum()))


def check(a: np.ndarray, functional: np.ndarray, differential: np.ndarray,
          untransported: np.ndarray, truth: np.ndarray) -> tuple[float, float, float, float]:
    """Claim: the functional transport (per-face on N, face areas ``a``) has L2 cosine ≥ 0.9
    with the truth and its norm within 20%; its L2 error is below 0.6× that of the field left
    untransported (the identity map: V1 at the same face, projected on N); the differential is
    farther from the truth in direction and in norm. Returns (cos, norm ratio) of the
    functional, then of the differential."""
    c2, q2 = cosine_and_ratio(a, functional, truth)
    c3, q3 = cosine_and_ratio(a, differential, truth)
    assert c2 >= 0.9 and 0.8 <= q2 <= 1.2, f"functional: cos {c2:.3f}, norm ratio {q2:.3f}"
    e2, e0 = relative_error(a, functional, truth), relative_error(a, untransported, truth)
    assert e2 < 0.6 * e0, f"functional error {e2:.3f}, the untransported field's {e0:.3f}"
    assert c2 > c3 and abs(np.log(q3)) > abs(np.log(q2)), (
        f"the differential (cos {c3:.3f}, ratio {q3:.3f}) is not farther from the truth")
    return c2, q2, c3, q3


M = datasets.model("spot")
v, faces = np.asarray(M.points, float), np.asarray(M.regular_faces)
N = pv.PolyData.from_regular_faces(deform(v), faces)
x = v[faces].mean(axis=1)
J = jacobian(x)
fd = np.stack([(deform(x + e) - deform(x - e)) / 2e-6 for e in 1e-6 * np.eye(3)], axis=2)
assert np.abs(fd - J).max() < 1e-6  # sanity check: the analytic Jacobian is T's differential

tri = fvfviz.core_mesh(M).tri
h = tri.mean_edge_length
rng = np.random.default_rng(0)
near = cKDTree(np.asarray(N.points)).query_ball_point(deform(v), JITTER * h)
noisy = np.array([rng.choice(b) for b in near], dtype=np.int64)  # M -> N, a few edges off
exact = np.arange(M.n_points)
print(f"noisy map: mean displacement "
      f"{np.linalg.norm(np.asarray(N.points)[noisy] - deform(v), axis=1).mean() / h:.2f} edge lengths")

# the field: ten vortices (alternating sign) and a sprinkle of sources and sinks
centres = v[faces[trace.even_faces(tri, N_BUMPS), 0]]
sign = np.where(np.arange(N_BUMPS) % 2 == 0, 1.0, -1.0)
f = (sign * np.exp(-((v[:, None] - centres) ** 2).sum(-1) / (2 * WIDTH ** 2))).sum(axis=1)
rot = np.asarray(M.fvf_gradient(f, rotated=True, name="r")["r"])
grad = np.asarray(M.fvf_gradient(np.sin(4 * v[:, 2]) * np.cos(3 * v[:, 0]), name="g")["g"])
M.cell_data["V1"] = rot + 0.3 * grad * np.linalg.norm(rot, axis=1).max() / np.linalg.norm(
    grad, axis=1).max()
N.cell_data["truth"] = push(J, np.asarray(N.cell_normals), np.asarray(M["V1"]))

# the noisy map tears the shape at the scale of its jitter, and fvfviz warns that a field
# transported by it cannot be trusted: that is the situation measured here
warnings.filterwarnings("ignore", category=fvfviz.TransportQualityWarning)
runs = {"pushforward": ("pushforward", noisy, {"n_functions": N_F}),
        "pushforward, N_f = 200": ("pushforward", noisy, {}),
        "potentials": ("potentials", noisy, {"n_functions": N_F}),
        "differential": ("differential", noisy, {}),
        "differential, exact map": ("differential", exact, {})}
out = {k: M.fvf_transport(N, "V1", correspondence=corr, method=method, **kw)
       for k, (method, corr, kw) in runs.items()}
areas = np.asarray(N.compute_cell_sizes(length=False, volume=False)["Area"])
truth = np.asarray(N["truth"])
n = np.asarray(N.cell_normals, float)
untransported = np.asarray(M["V1"]) - np.einsum("ij,ij->i", np.asarray(M["V1"]), n)[:, None] * n
fields = {k: np.asarray(o["transported"]) for k, o in out.items()}
for k, V in {**fields, "untransported (identity)": untransported}.items():
    c, q = cosine_and_ratio(areas, V, truth)
    print(f"{k:>26}: cos {c:.3f}, |V2|/|truth| {q:.3f}, "
          f"L2 error {relative_error(areas, V, truth):.3f}")
c2, q2, c3, q3 = check(areas, fields["pushforward"], fields["differential"], untransported, truth)

# %%
# one colour range for the four panels (compared): the truth's, the robust 2-98% range of its
# norm (area-weighted), on a log scale (it spans 1.4 decades: linear, most of the surface would
# be the map's darkest tenth); norms above it are red, so the differential's ringing reads as
# out of range instead of setting the range


def side(mesh) -> list:
    """Spot stands y-up, its head towards -z: seen from its left side (+x), a little from above
    and from the front."""
    c = np.asarray(mesh.center)
    eye = c + 1.25 * mesh.length * np.array([0.9, 0.3, -0.3])
    return [tuple(eye), tuple(c), (0.0, 1.0, 0.0)]


(lo, hi), _ = fvfviz.render.robust_clim(np.linalg.norm(truth, axis=1), weights=areas)
above = {k: float(areas[np.linalg.norm(V, axis=1) > hi].sum() / areas.sum())
         for k, V in fields.items()}
print(f"colour range (the truth's) {lo:.2g}..{hi:.2g}; share of N above it: "
      f"functional {above['pushforward']:.3f}, differential {above['differential']:.3f}")
style = {"lic": True, "clim": (lo, hi), "log_scale": True, "above_color": OUT_OF_RANGE}
fvfviz.plot_panels([
    {"mesh": M, "field": "V1", "title": "$V_1$ on M (spot)", "camera_position": side(M), **style},
    {"mesh": N, "field": "truth", "title": "truth $dT(V_1)$ on N", "camera_position": side(N),
     **style},
    {"mesh": out["pushforward"], "field": "transported",
     "title": f"functional, noisy map (cos {c2:.2f})", "camera_position": side(N), **style},
    {"mesh": out["differential"], "field": "transported",
     "title": f"differential, noisy map (cos {c3:.2f})", "camera_position": side(N), **style},
], fvfviz.figure_path("fig05_transport.png"), rows=2, panel_size=(1000, 700))
