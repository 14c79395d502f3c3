"""
The three Killing fields of the sphere and their bracket (paper Fig. 4)
=======================================================================

Killing fields are the fields whose operators commute with the Laplacian (Lemma 2.2); the
sphere has exactly three, the rotations. Killing fields form a Lie algebra (Lemma 2.3), so the
bracket ``V4 = [V1, V2]`` of two of them is again Killing: on the sphere, the third one.

Claim checked (``check``; random tangent fields fail it, ``tests/test_gallery_claims.py``):
three AKVFs with tiny residuals span the rotations (fit residual < 5% for each axis), the fourth
residual is far larger, and ``[V1, V2]`` is parallel to V3 (``|cos| > 0.95``).
"""

# %%
import numpy as np

import fvfviz
from fvfviz import datasets
from fvfviz.core import dec, metrics, shapes
from fvfviz.render import robust_clim


def check(tri, F: np.ndarray, residuals: np.ndarray, bracket: np.ndarray) -> None:
    """Claim: the fields ``F`` (3, n_faces, 3) span the three rotations of the unit sphere ``tri``
    (fit residual < 5% per axis), the fourth AKVF residual is > 10× the first three's, and
    ``bracket = [F0, F1]`` is parallel to ``F2`` (``|cos| > 0.95``)."""
    c = tri.vertices[tri.faces].mean(axis=1)
    for axis in np.eye(3):
        fit = metrics.fit_residual(tri, F, dec.tangent_part(tri, np.cross(axis, c))[0])
        assert fit < 0.05, f"the rotation about {axis} is fitted with residual {fit:.3f}"
    assert residuals[3] > 10 * residuals[:3].max(), f"residuals {residuals}"
    cos = metrics.cosine(tri, bracket, F[2])
    print(f"cos([V1, V2], V3) = {cos:.4f}")
    assert abs(cos) > 0.95, f"cos([V1, V2], V3) = {cos:.3f}"


mesh = datasets.sphere(4)
mesh.points = mesh.points @ shapes.random_rotation(4).T  # any orientation
tri = fvfviz.core_mesh(mesh).tri
out = mesh.fvf_akvf(4)
res = out.field_data["akvf_residuals"]
print("AKVF residuals:", np.round(res, 4))
F = np.stack([np.asarray(out[f"akvf_{k}"]) for k in range(3)])
b = out.fvf_lie_bracket("akvf_0", "akvf_1", name="V4")
check(tri, F, np.asarray(res), np.asarray(b["V4"]))

# %%
# V1, V2, V3 on one colour range (the AKVFs have unit L2 norm), its bar shown once, right of V3;
# the bracket on its own range and bar (its size is that of a product of two fields). Arrowheads
# give the directions: the bracket turns about V3's axis, here the opposite way (its measured
# cosine with V3 is in the title; the sign and scale of an AKVF are arbitrary).
lim = robust_clim(np.linalg.norm(F, axis=2).ravel(), weights=np.tile(dec.face_areas(tri), 3))[0]
cos = metrics.cosine(tri, np.asarray(b["V4"]), F[2])
heads = {"arrowheads": True, "n_seeds": 90}
fvfviz.plot_panels([
    {"mesh": out, "field": f"akvf_{k}", "title": f"$V_{k + 1}$", "clim": lim,
     "show_bar": k == 2, **heads}
    for k in range(3)
] + [{"mesh": b, "field": "V4", "title": rf"$V_4 = [V_1, V_2]$,  $\cos(V_4, V_3) = {cos:.2f}$",
      **heads}], fvfviz.figure_path("fig04_sphere_killing.png"), panel_size=(640, 720))
