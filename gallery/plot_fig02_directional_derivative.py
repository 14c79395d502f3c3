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

# %%
# V and ∇f as flow lines with arrowheads; D_V f on a symmetric range (its sign matters). The black
# curve is the zero set of D_V f, drawn on every field panel too: on the sphere V crosses it at
# right angles while ∇f runs along it (V ⟂ ∇f there). On spot the red dot is the vertex above
# where V ⟂ ∇f on every face around it: a zero of D_V f.
mesh.cell_data["V"] = V
mesh.cell_data["grad f"] = grad
mesh.point_data["f"] = f
mesh.point_data["D_V f"] = Df
spot.point_data["f"] = fs
spot.cell_data["grad f"] = gs
spot.point_data["D_V f"] = Dfs
zero = {"lines": mesh.contour([0.0], scalars="D_V f"), "lines_color": "black", "lines_width": 4}
zero_spot = {"lines": spot.contour([0.0], scalars="D_V f"), "lines_color": "black",
             "lines_width": 3}
lim = float(np.percentile(np.abs(Dfs), 99))  # symmetric range: the sign of D_V f matters
cam = [tuple(np.asarray(spot.center) + 1.7 * spot.length * view),
       tuple(spot.center), (0, 1, 0)]
heads = {"arrowheads": True}
grad_bar = r"$|\nabla f|$"
fvfviz.plot_panels([
    {"mesh": mesh, "field": "V", "title": r"$V$ (black: $D_V f = 0$)", "n_seeds": 70,
     "time": 0.8, **heads, **zero},
    {"mesh": mesh, "scalars": "f", "title": r"$f = x + z^2/2$", "bar_title": "$f$"},
    {"mesh": mesh, "field": "grad f", "title": r"$\nabla f$", "n_seeds": 70, "time": 0.6,
     "bar_title": grad_bar, **heads, **zero},
    {"mesh": mesh, "scalars": "D_V f", "title": r"$D_V f = \langle\nabla f, V\rangle = -y$",
     "cmap": "coolwarm", "clim": (-1.0, 1.0), "bar_title": "$D_V f$", **zero},
] + [dict(spec, mesh=spot, camera_position=cam, markers=[([st.vertices[mark]], "red", 22)])
     for spec in (
    {"field": "akvf_0", "title": r"spot: $V$ (AKVF)", "n_seeds": 90, **heads},
    {"scalars": "f", "title": r"$f = y + 0.3 \sin 4z$", "bar_title": "$f$"},
    {"field": "grad f", "title": r"$\nabla f$", "n_seeds": 90, "bar_title": grad_bar, **heads},
    {"scalars": "D_V f", "title": r"$D_V f$ (red: $V \perp \nabla f$)", "cmap": "coolwarm",
     "clim": (-lim, lim), "bar_title": "$D_V f$", **zero_spot})],
    fvfviz.figure_path("fig02_directional_derivative.png"), rows=2, panel_size=(640, 720))
