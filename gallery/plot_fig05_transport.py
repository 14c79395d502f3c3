"""
Transporting a field between shapes with a functional map (paper Fig. 5)
========================================================================

Given a map T: M → N, a field V1 on M is pushed to N by conjugating its operator with the
functional map of T (Lemma 2.4): ``D_V2 = T_F⁻¹ D_V1 T_F``. The alternative, pushing vectors by
the differential of the piecewise-affine map, is local and noisy. The two shapes may have
different connectivity.

Shapes: the lion and the cat of ``../shared/meshes`` (different connectivity) with the shared
point-to-point map ``lion2cat``, or, when that folder is absent, an icosphere and a deformed
UV-ellipsoid.

Claims checked: (1) on a pair with a known answer (an icosphere and a rotated, differently
meshed sphere, T a rotation) the functional transport of a rotation field is the rotated field
(cosine > 0.95); (2) on the figure's pair, the functional transport is smoother than the
differential one (smaller mean angle between neighbouring faces), as in the paper.
"""

# %%
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import fvfviz
from fvfviz import datasets
from fvfviz._bridge import bridge
from fvfviz.core import dec, metrics, shapes
from fvfviz.core.cache import default_cache
from fvfviz.io import read_mesh

shared = datasets.shared_meshes() or Path("/nonexistent")
if (shared / "lion2cat").is_file():
    M = read_mesh(shared / "lion-00.off")
    N = read_mesh(shared / "cat-00.off")
    corr = np.loadtxt(shared / "lion2cat", dtype=np.int64)  # lion point -> cat point
    name = "lion -> cat"
else:
    M = datasets.sphere(4)
    N = datasets.ellipsoid(1.0, 1.0, nu=64, nz=40)
    N.points = N.points * [1.3, 1.0, 0.8]
    corr = cKDTree(N.points).query(M.points * [1.3, 1.0, 0.8])[1]
    name = "sphere -> ellipsoid"

# A smooth, large-scale field on M: the rotated gradient of the first non-constant eigenfunction
tm = bridge(M).tri
phi1 = default_cache.lb(tm, 80).evecs[:, 1]
Mv = M.copy()
Mv.cell_data["V1"] = dec.rotate_field(tm, dec.gradient(tm, phi1))
V2 = Mv.fvf_transport(N, "V1", correspondence=corr, n_functions=80, n_basis_fields=80)
V3 = Mv.fvf_transport(N, "V1", correspondence=corr, method="differential")

tri = bridge(N).tri


def roughness(V: np.ndarray) -> float:
    """Mean angle (degrees) between the vectors of neighbouring faces."""
    ef = tri.edge_faces[(tri.edge_faces >= 0).all(axis=1)]
    return float(np.nanmean(metrics.angles_deg(V[ef[:, 0]], V[ef[:, 1]])))


r2, r3 = roughness(np.asarray(V2["transported"])), roughness(np.asarray(V3["transported"]))
print(f"{name}: mean neighbour angle functional {r2:.2f}°, differential {r3:.2f}°")
assert r2 < r3

# A pair with a known answer: T = a rotation Q between two different meshes of the sphere.
Q = shapes.random_rotation(7)
A = datasets.sphere(4)
B = datasets.ellipsoid(1.0, 1.0, nu=64, nz=40)
B.points = B.points @ Q.T
A.cell_data["rot"] = np.cross([0.3, -0.4, 0.87], A.cell_centers().points)
expected = np.cross(Q @ [0.3, -0.4, 0.87], B.cell_centers().points)
got = A.fvf_transport(B, "rot", correspondence=cKDTree(B.points).query(A.points @ Q.T)[1],
                      n_functions=64, n_basis_fields=64)["transported"]
exact = metrics.cosine(bridge(B).tri, got, expected)
print(f"known answer (rotation): cosine {exact:.4f}")
assert exact > 0.95

# %%
fvfviz.plot_panels([
    {"mesh": Mv, "field": "V1", "title": "V1 on M"},
    {"mesh": V2, "field": "transported", "title": "V2 = T_F^-1 D_V1 T_F"},
    {"mesh": V3, "field": "transported", "title": "V3 = dT(V1)"},
], fvfviz.figure_path("fig05_transport.png"), camera_position="yz", link_views=False)
