"""
Transporting a field between shapes with a functional map (paper Fig. 5)
========================================================================

Given a map T: M → N, a field V1 on M is pushed to N by Lemma 2.4: ``D_V2 = T_F⁻¹ D_V1 T_F``,
the operator that acts on a function g of N as V1 acts on g ∘ T. fvfviz solves it through the
field's Hodge potentials (``V1 = ∇u + N × ∇v + h``): u and v are transported as functions by the
functional map, the harmonic part by the operator relation (see :mod:`fvfviz.core.maps`). The
paper's literal least-squares fit of the target's basis operators (``method="operator"``) is
ill-posed on real maps and returned fields 8–55× too large here; the pushed differential of the
piecewise-affine map (``method="differential"``) is the paper's local, noisy baseline.

Shapes: two poses of the camel (``camel-gallop-03`` → ``camel-gallop-01``, different vertex lists)
with the shared map ``camel-3_to_1``, or, when ``../shared`` is absent, an icosphere and a
deformed UV-ellipsoid with the nearest-point map.

Ground truth that needs no inverse map: pick a smooth g on N (here its coordinate y), pull it
back exactly through the map (``f = g ∘ T``), transport ``N × ∇f``; the answer is ``N × ∇g``.

Claims checked: the functional transport is within ``cos ≥ 0.9`` (L2 cosine) and 20% in L2 norm
of the truth; the differential baseline is farther from it.
"""

# %%
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import fvfviz
from fvfviz import datasets
from fvfviz.io import read_mesh

# camel-01 holds 2 duplicate faces and 4 pinch vertices: every filter fixes them losslessly
# and says so with a MeshFixWarning
warnings.simplefilter("ignore", fvfviz.MeshFixWarning)
shared = datasets.shared_meshes() or Path("/nonexistent")
if (shared / "camel-3_to_1").is_file():
    M = read_mesh(shared / "camel-gallop-03.off")
    N = read_mesh(shared / "camel-gallop-01.off")
    corr = np.loadtxt(shared / "camel-3_to_1", dtype=np.int64)  # camel-03 point -> camel-01 point
    name = "camel-03 -> camel-01"
else:
    M = datasets.sphere(4)
    N = datasets.ellipsoid(1.0, 1.0, nu=64, nz=40)
    N.points = N.points * [1.3, 1.0, 0.8]
    corr = cKDTree(N.points).query(M.points * [1.3, 1.0, 0.8])[1]
    name = "sphere -> ellipsoid"


def cosine_and_ratio(mesh, V, W) -> tuple[float, float]:
    """L2 cosine <V, W> / (|V| |W|) and |V| / |W| over the surface (face-area weights)."""
    a = np.asarray(mesh.compute_cell_sizes(length=False, volume=False)["Area"])
    vw, vv, ww = (float((a * np.einsum("ij,ij->i", p, q)).sum()) for p, q in
                  ((V, W), (V, V), (W, W)))
    return vw / np.sqrt(vv * ww), np.sqrt(vv / ww)


g = np.asarray(N.points[:, 1], float)
truth = N.fvf_gradient(g, rotated=True, name="truth")
Mv = M.fvf_gradient(g[corr], rotated=True, name="V1")
V2 = Mv.fvf_transport(N, "V1", correspondence=corr)
V3 = Mv.fvf_transport(N, "V1", correspondence=corr, method="differential")

T = np.asarray(truth["truth"])
c2, q2 = cosine_and_ratio(N, np.asarray(V2["transported"]), T)
c3, q3 = cosine_and_ratio(N, np.asarray(V3["transported"]), T)
print(f"{name}: functional cos {c2:.3f}, |V2|/|truth| {q2:.3f}; "
      f"differential cos {c3:.3f}, |V3|/|truth| {q3:.3f}; "
      f"map distortion {V2.field_data['transported_map_distortion'][0]:.2f}")
assert c2 >= 0.9 and 0.8 <= q2 <= 1.2
assert c2 > c3

# %%
clim = (0.0, float(np.percentile(np.linalg.norm(T, axis=1), 99)))  # one range: compared
fvfviz.plot_panels([
    {"mesh": Mv, "field": "V1", "title": "V1 = N x grad(g o T) on M", "clim": clim},
    {"mesh": truth, "field": "truth", "title": "truth N x grad g on N", "clim": clim},
    {"mesh": V2, "field": "transported", "title": "functional (Lemma 2.4)", "clim": clim},
    {"mesh": V3, "field": "transported", "title": "differential dT(V1)", "clim": clim},
], fvfviz.figure_path("fig05_transport.png"), camera_position="xz", link_views=False)
