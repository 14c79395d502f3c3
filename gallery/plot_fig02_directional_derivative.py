"""
The operator of a vector field: D_V f = ⟨∇f, V⟩ (paper Fig. 2)
==============================================================

A vector field V acts on a function f by the directional derivative ``D_V f = ⟨∇f, V⟩``.
The discrete operator ``D_V = W⁻¹ S`` (Eq. 10) is the per-face inner product averaged to the
vertices (Eq. 11, ``D_V = P D^F_V``). Where V is orthogonal to ∇f the derivative vanishes.

Claims checked (``check_closed_form``, ``check_vanishes``; a sign-flipped or rotated field fails
them, ``tests/test_gallery_claims.py``): on the sphere, for the rotation about z and
``f = x + z²/2``, ``D_V f = -y`` in closed form (within 1%); on the real model spot (bottom row),
at the marked point, where V ⟂ ∇f, ``D_V f`` is below a tenth of its median size.

Sanity checks, not claims (they hold for any field, being the code's own identities): the sparse
matrix ``D_V`` applied to f equals ``P ⟨∇f, V⟩`` to round-off, and Lemma 4.3 (summation by parts)
holds to round-off on spot.
"""

# %%
import warnings

import numpy as np

import fvfviz
from fvfviz import datasets
from fvfviz.core import dec, face_to_vertex_operator, hat_operator


def check_closed_form(Df: np.ndarray, y: np.ndarray) -> float:
    """Claim: ``D_V f = -y`` on the sphere (rotation about z, ``f = x + z²/2``), relative L2
    error below 1%. Returns the error."""
    err = float(np.sqrt(np.mean((Df + y) ** 2) / np.mean(y ** 2)))
    assert err < 0.01, f"D_V f is {err:.3f} (relative L2) from the closed form -y"
    return err


def check_vanishes(Df: np.ndarray, mark: int) -> None:
    """Claim: where V ⟂ ∇f (vertex ``mark``), ``D_V f`` is below a tenth of its median size."""
    assert abs(Df[mark]) < 0.1 * np.median(np.abs(Df)), (
        f"|D_V f| = {abs(Df[mark]):.2e} at the marked vertex, median {np.median(np.abs(Df)):.2e}")


mesh = datasets.sphere(4)
tri = fvfviz.core_mesh(mesh).tri
c = mesh.cell_centers().points
V = dec.tangent_part(tri, np.cross([0.0, 0.0, 1.0], c))[0]  # rotation about z
f = np.asarray(mesh.points[:, 0] + 0.5 * mesh.points[:, 2] ** 2)  # a smooth function
grad = dec.gradient(tri, f)
D = hat_operator(tri, V)
Df = D @ f
expected = face_to_vertex_operator(tri) @ np.einsum("ij,ij->i", grad, V)
print("max |D_V f - P<grad f, V>| =", np.abs(Df - expected).max())
assert np.abs(Df - expected).max() < 1e-12 * np.abs(Df).max()  # sanity check: Eq. 11 itself

# D_V f = -y exactly for f = x in the smooth case; here f = x + z²/2: D_V f = -y (z² is invariant)
y = tri.vertices[:, 1]
print(f"relative L2 error against -y: {check_closed_form(Df, y):.4f}")

# %%
# On a real model (spot, shipped, CC0): V its first AKVF, f a height function. Lemma 4.3,
# summation by parts against the vertex divergence, holds exactly on any closed mesh:
# Σ w (D_V f) = -Σ w f div(V) with fvfviz's sign of div (see fvfviz.core.dec.divergence).
with warnings.catch_warnings():  # spot has no exact Killing field: its AKVF is approximate
    warnings.simplefilter("ignore", fvfviz.AKVFQualityWarning)
    spot = datasets.model("spot").fvf_akvf(1)
st = fvfviz.core_mesh(spot).tri
Vs = np.asarray(spot["akvf_0"])
fs = st.vertices[:, 1] + 0.3 * np.sin(4 * st.vertices[:, 2])
Ds = hat_operator(st, Vs)
Dfs = Ds @ fs
w = dec.vertex_areas(st)
lhs, rhs = float(w @ Dfs), float(-(w * fs) @ dec.divergence(st, Vs))
scale = float(w @ np.abs(Dfs))
print(f"spot, Lemma 4.3: sum w D_V f = {lhs:.3e}, -sum w f div V = {rhs:.3e} "
      f"(scale {scale:.3e})")
assert abs(lhs - rhs) < 1e-12 * scale  # sanity check: an identity of the discretization
# the marked point: a vertex where V is orthogonal to grad f on every face around it (among
# vertices on the camera's side with a strong field and gradient): D_V f nearly vanishes there
gs = dec.gradient(st, fs)
cos_f = np.abs(np.einsum("ij,ij->i", Vs, gs)) / (np.linalg.norm(Vs, axis=1)
                                                 * np.linalg.norm(gs, axis=1))
worst = np.zeros(st.n_vertices)
np.maximum.at(worst, st.faces.ravel(), np.repeat(cos_f, 3))
strong = np.abs(face_to_vertex_operator(st) @ (np.linalg.norm(Vs, axis=1)
                                               * np.linalg.norm(gs, axis=1)))
view = np.array([0.6, 0.3, 0.75])  # the camera's side of spot (see the figure below)
ok = (strong > np.percentile(strong, 50)) & ((st.vertices - st.vertices.mean(0)) @ view > 0.3)
mark = int(np.flatnonzero(ok)[np.argmin(worst[ok])])
print(f"marked vertex: |cos(V, grad f)| <= {worst[mark]:.3f} on its faces, |D_V f| there "
      f"{abs(Dfs[mark]):.2e} vs median {np.median(np.abs(Dfs)):.2e}")
check_vanishes(Dfs, mark)

mesh.cell_data["V"] = V
mesh.cell_data["grad f"] = grad
mesh.point_data["f"] = f
mesh.point_data["D_V f"] = Df
spot.point_data["f"] = fs
spot.cell_data["grad f"] = gs
spot.point_data["D_V f"] = Dfs
lim = float(np.percentile(np.abs(Dfs), 99))  # symmetric range: the sign of D_V f matters
cam = [tuple(np.asarray(spot.center) + 1.7 * spot.length * view),
       tuple(spot.center), (0, 1, 0)]
# flow lines long enough to read as circles (V) and meridians (∇f); the marked vertex large
# enough to find at column width
fvfviz.plot_panels([
    {"mesh": mesh, "field": "V", "title": "V", "n_seeds": 90, "time": 0.8},
    {"mesh": mesh, "scalars": "f", "title": "f"},
    {"mesh": mesh, "field": "grad f", "title": "∇f", "n_seeds": 90, "time": 0.6,
     "bar_title": "∣∇f∣"},
    {"mesh": mesh, "scalars": "D_V f", "title": "D_V f = ⟨∇f, V⟩", "cmap": "coolwarm"},
] + [dict(spec, mesh=spot, camera_position=cam, markers=[([st.vertices[mark]], "red", 18)])
     for spec in (
    {"field": "akvf_0", "title": "spot: V (AKVF; red dot: V ⊥ ∇f)", "n_seeds": 120},
    {"scalars": "f", "title": "f"},
    {"field": "grad f", "title": "∇f", "n_seeds": 120, "bar_title": "∣∇f∣"},
    {"scalars": "D_V f", "title": "D_V f", "cmap": "coolwarm", "clim": (-lim, lim)})],
    fvfviz.figure_path("fig02_directional_derivative.png"), rows=2)
