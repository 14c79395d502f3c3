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
fvfviz.plot_panels([
    {"mesh": out, "field": "akvf_0", "title": "V1"},
    {"mesh": out, "field": "akvf_1", "title": "V2"},
    {"mesh": out, "field": "akvf_2", "title": "V3"},
    {"mesh": b, "field": "V4", "title": "V4 = [V1, V2]"},
], fvfviz.figure_path("fig04_sphere_killing.png"))
