"""
Transporting a field between shapes with a functional map (paper Fig. 5)
========================================================================

Given a map T: M → N, a field V1 on M is pushed to N by Lemma 2.4: ``D_V2 = T_F⁻¹ D_V1 T_F``,
the operator that acts on a function g of N as V1 acts on g ∘ T. For a near-isometry such as
these two poses, with a field that comes from the map itself, this figure solves it through the
field's Hodge potentials (``method="potentials"``, ``V1 = ∇u + N × ∇v + h``): u and v are
transported as functions by the functional map, the harmonic part by the operator relation (see
:mod:`fvfviz.core.maps`). The filters' default, ``method="pushforward"``, is the push-forward
``dT(V1)`` for any smooth map (``D_V1`` of the map's low-passed coordinate functions); here it
would also carry the vertex map's snapping noise that ``N × ∇(g ∘ T)`` picks up. The
paper's literal least-squares fit of the target's basis operators (``method="operator"``) is
ill-posed on real maps and returned fields 8–55× too large here; the pushed differential of the
piecewise-affine map (``method="differential"``) is the paper's local, noisy baseline. It is
computed fairly: faces that the vertex-to-vertex map collapses (a corner pair on one target
vertex, where the differential is singular) push nothing, so each target face receives the
differential of source faces that truly land on it. As in the paper, the fields are drawn
with line integral convolution (LIC).

Shapes: two poses of the camel (``camel-gallop-03`` → ``camel-gallop-01``, different vertex lists)
and their smooth correspondence, all shipped with fvfviz (``datasets.model``,
``datasets.correspondence``).

Ground truth that needs no inverse map: pick a smooth g on N (here its coordinate y), pull it
back exactly through the map (``f = g ∘ T``), transport ``N × ∇f``; the answer is ``N × ∇g``.

Claims checked (``check``; a sign-flipped or random transported field fails it,
``tests/test_gallery_claims.py``): the functional transport is within ``cos ≥ 0.9`` (L2 cosine;
a sign error would give ≤ -0.9) and 20% in L2 norm of the truth; the fair differential baseline
is farther from the truth both in direction (measured: cos 0.89 vs 0.95) and in norm (1.36× vs
0.98×).
"""

# %%
import warnings

import numpy as np

import fvfviz
from fvfviz import datasets

# camel-01 holds 2 duplicate faces and 4 pinch vertices: every filter fixes them losslessly
# and says so with a MeshFixWarning
warnings.simplefilter("ignore", fvfviz.MeshFixWarning)
# the two camel poses and their smooth correspondence ship with fvfviz (datasets.MODELS)
M = datasets.model("camel-gallop-03")
N = datasets.model("camel-gallop-01")
corr = datasets.correspondence("camel-gallop-03", "camel-gallop-01")  # camel-03 -> camel-01
name = "camel-03 -> camel-01"


def cosine_and_ratio(a: np.ndarray, V, W) -> tuple[float, float]:
    """L2 cosine <V, W> / (|V| |W|) and |V| / |W| over the surface (face areas ``a``)."""
    vw, vv, ww = (float((a * np.einsum("ij,ij->i", p, q)).sum()) for p, q in
                  ((V, W), (V, V), (W, W)))
    return vw / np.sqrt(vv * ww), np.sqrt(vv / ww)


def check(a: np.ndarray, functional: np.ndarray, differential: np.ndarray,
          truth: np.ndarray) -> tuple[float, float, float, float]:
    """Claim: the functional transport (per-face, face areas ``a``) has L2 cosine ≥ 0.9 with the
    truth and its norm within 20%; the differential is farther in direction and in norm.
    Returns (cos, norm ratio) of the functional, then of the differential."""
    c2, q2 = cosine_and_ratio(a, functional, truth)
    c3, q3 = cosine_and_ratio(a, differential, truth)
    assert c2 >= 0.9 and 0.8 <= q2 <= 1.2, f"functional: cos {c2:.3f}, norm ratio {q2:.3f}"
    assert c2 > c3 and abs(np.log(q3)) > abs(np.log(q2)), (
        f"the differential (cos {c3:.3f}, ratio {q3:.3f}) is not farther from the truth")
    return c2, q2, c3, q3


g = np.asarray(N.points[:, 1], float)
truth = N.fvf_gradient(g, rotated=True, name="truth")
Mv = M.fvf_gradient(g[corr], rotated=True, name="V1")
V2 = Mv.fvf_transport(N, "V1", correspondence=corr, method="potentials")
V3 = Mv.fvf_transport(N, "V1", correspondence=corr, method="differential")

areas = np.asarray(N.compute_cell_sizes(length=False, volume=False)["Area"])
c2, q2, c3, q3 = check(areas, np.asarray(V2["transported"]), np.asarray(V3["transported"]),
                       np.asarray(truth["truth"]))
print(f"{name}: functional cos {c2:.3f}, |V2|/|truth| {q2:.3f}; "
      f"differential cos {c3:.3f}, |V3|/|truth| {q3:.3f}; "
      f"map distortion {V2.field_data['transported_map_distortion'][0]:.2f}")

# %%
# one colour range for the four panels (compared): the robust 2-98% range of all their norms


def side(mesh):
    """The camels stand y-up, facing -z: seen from their left side (+x)."""
    c = np.asarray(mesh.center)
    eye = c + np.array([1.25 * mesh.length, 0.0, 0.0])
    return [tuple(eye), tuple(c), (0.0, 1.0, 0.0)]


fvfviz.plot_panels([
    {"mesh": Mv, "field": "V1", "title": "V₁ = N × ∇(g ∘ T) on M", "lic": True,
     "camera_position": side(Mv)},
    {"mesh": truth, "field": "truth", "title": "truth N × ∇g on N", "lic": True,
     "camera_position": side(N)},
    {"mesh": V2, "field": "transported", "title": "functional (Lemma 2.4)", "lic": True,
     "camera_position": side(N)},
    {"mesh": V3, "field": "transported", "title": "differential dT(V₁)", "lic": True,
     "camera_position": side(N)},
], fvfviz.figure_path("fig05_transport.png"), rows=2, panel_size=(1100, 760), share_clim=True)
