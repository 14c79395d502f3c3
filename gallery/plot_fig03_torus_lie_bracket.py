"""
Commuting fields on the torus and the Lie bracket (paper Fig. 3)
================================================================

The toroidal rotation V1 and the poloidal coordinate field V2 commute: ``[V1, V2] = 0``.
Scaling V2 by a function s that varies along V1 gives ``[V1, s V2] = V1(s) V2``, parallel to V2.
Brackets are commutators of operators, ``D_1 D_2 - D_2 D_1`` (Eq. 5), projected back on the
basis operators.

Claims checked (``check_brackets``, ``check_order``; a sign-flipped bracket, a non-commuting
pair or a bracket that does not converge fails them, ``tests/test_gallery_claims.py``):
``|[V1, V2]| ≤ 1% of |[V1, s V2]|``, ``[V1, s V2] ∥ V2`` (cosine with the closed form
``-0.5 sin(u) V2`` above 0.95), and the bracket of the commuting pair falls like ``h²`` under
refinement.

**The paper's 1e-8 is not reproduced.** The paper reports an average norm of ``[V1, V2]`` "on
the order of 1e-8" with the operators of its Section 4. Here V1 (``|V1| = ρ ≈ 1``) and V2
(``|V2| = r = 0.4``) are sampled analytically on each face; the average norm of their computed
bracket (N_f = N_D = 150) converges to 0 like ``h²``:

======== ============================== ======================================
grid     average ``|[V1, V2]|`` (ours)  hat-basis ``‖D1 D2 - D2 D1‖ / ‖D1 D2‖``
======== ============================== ======================================
48×24    5.0e-3                         7.9e-3
96×48    1.3e-3                         2.0e-3
128×64   7.5e-4                         1.1e-3
192×96   3.3e-4                         5.0e-4
======== ============================== ======================================

(against ``avg |V1||V2| = 0.43``). The hat-basis commutator itself — Eq. 10–11 with no spectral
truncation and no projection — is of the same size and order, so the residual is the
discretization of the two fields as piecewise-constant face vectors, not the spectral method.
Reaching 1e-8 this way would need a grid about 10⁴ times finer in each direction; we found no
construction of the two fields in the paper's text that gives it (fields taken exactly as basis
combinations commute no better: their projections are what is measured above), so we report the
convergence instead.
"""

# %%
import numpy as np

import fvfviz
from fvfviz import datasets
from fvfviz.core import dec, metrics


def check_brackets(tri, b12: np.ndarray, b13: np.ndarray, closed_form: np.ndarray) -> None:
    """Claim: ``|[V1, V2]| ≤ 1%`` of ``|[V1, s V2]|`` and ``[V1, s V2]`` has L2 cosine > 0.95 with
    its closed form ``V1(s) V2`` (per-face fields on ``tri``)."""
    ratio = metrics.l2_norm(tri, b12) / metrics.l2_norm(tri, b13)
    parallel = metrics.cosine(tri, b13, closed_form)
    print(f"|[V1,V2]| / |[V1,sV2]| = {ratio:.4f};  cos([V1,sV2], V1(s) V2) = {parallel:.4f}")
    assert ratio <= 0.01, f"[V1, V2] is {ratio:.3f} of [V1, s V2]: the pair does not commute"
    assert parallel > 0.95, f"cos([V1, s V2], V1(s) V2) = {parallel:.3f}"


def check_order(coarse: float, mid: float, fine: float) -> None:
    """Claim: the average |[V1, V2]| falls like h² on the 48×24, 96×48, 128×64 tori."""
    assert coarse / mid > 3.0, f"h halved: |[V1, V2]| fell by {coarse / mid:.2f} (h² gives 4)"
    assert mid / fine > 1.5, f"h times 3/4: |[V1, V2]| fell by {mid / fine:.2f} (h² gives 1.78)"


R, r = 1.0, 0.4
mesh = datasets.torus(128, 64, R=R, r=r)
tri = fvfviz.core_mesh(mesh).tri
c = mesh.cell_centers().points
u = np.arctan2(c[:, 1], c[:, 0])
w = np.arctan2(c[:, 2], np.hypot(c[:, 0], c[:, 1]) - R)
V1 = dec.tangent_part(tri, np.stack([-c[:, 1], c[:, 0], 0 * u], 1))[0]
V2 = dec.tangent_part(tri, r * np.stack([-np.sin(w) * np.cos(u), -np.sin(w) * np.sin(u),
                                         np.cos(w)], 1))[0]
s = 1.0 + 0.5 * np.cos(u)
mesh.cell_data["V1"], mesh.cell_data["V2"], mesh.cell_data["s V2"] = V1, V2, s[:, None] * V2
kw = {"n_functions": 150, "n_basis_fields": 150}
both = mesh.fvf_lie_bracket("V1", "V2", name="[V1,V2]", **kw)
b12 = both["[V1,V2]"]
out = mesh.fvf_lie_bracket("V1", "s V2", name="[V1,sV2]", **kw)
b13 = out["[V1,sV2]"]
check_brackets(tri, b12, b13, (-0.5 * np.sin(u))[:, None] * V2)


def area_mean(tri, F: np.ndarray) -> float:
    """Area-weighted average of the pointwise norm of the per-face field ``F`` (n_faces, 3)."""
    a = dec.face_areas(tri)
    return float((a * np.linalg.norm(F, axis=1)).sum() / a.sum())


def average_bracket(nu: int, nv: int) -> float:
    """Average norm of the computed [V1, V2] on a nu × nv torus."""
    m = datasets.torus(nu, nv, R=R, r=r)
    t = fvfviz.core_mesh(m).tri
    cc = m.cell_centers().points
    uu = np.arctan2(cc[:, 1], cc[:, 0])
    ww = np.arctan2(cc[:, 2], np.hypot(cc[:, 0], cc[:, 1]) - R)
    m.cell_data["V1"] = dec.tangent_part(t, np.stack([-cc[:, 1], cc[:, 0], 0 * uu], 1))[0]
    m.cell_data["V2"] = dec.tangent_part(t, r * np.stack(
        [-np.sin(ww) * np.cos(uu), -np.sin(ww) * np.sin(uu), np.cos(ww)], 1))[0]
    return area_mean(t, m.fvf_lie_bracket("V1", "V2", name="b", **kw)["b"])


def sci(x: float) -> str:
    """``x`` as mathtext with two significant digits: ``0.13``, ``7.5\\cdot10^{-4}``."""
    if 0.01 <= abs(x) < 100:
        return f"{x:.2g}"
    mantissa, exponent = f"{x:.1e}".split("e")
    return rf"{mantissa}\cdot10^{{{int(exponent)}}}"


# the 128x64 torus is the figure's own mesh: its bracket b12 is already computed
coarse, mid, fine = average_bracket(48, 24), average_bracket(96, 48), area_mean(tri, b12)
print(f"average |[V1, V2]|: {coarse:.2e} (48x24), {mid:.2e} (96x48), {fine:.2e} (128x64)")
check_order(coarse, mid, fine)  # measured: 3.8 and 1.76

# %%
# Top row: the fields, on one colour range (``|V2| = r`` is constant, ``|s V2| = s r``). Bottom
# row: the two computed brackets and the closed form of the second, on one linear range: the
# bracket of the commuting pair is black everywhere, ``[V1, s V2]`` has the norm and the flow
# lines of ``V1(s) V2 = -sin(u)/2 V2`` (parallel to V2, its direction flipping where sin u does).
# The titles give the measured average norms; each row's one range has one bar, on its right.
closed = (-0.5 * np.sin(u))[:, None] * V2
mesh.cell_data["closed"] = closed
v_lim = (0.0, float(max(np.linalg.norm(F, axis=1).max() for F in (V1, V2))))
b_lim = (0.0, float(np.percentile(np.linalg.norm(b13, axis=1), 99)))
cam = [(2.3, -2.3, 3.3), (0, 0, 0), (0, 0, 1)]  # from 45° above: the torus fills the panel
arrows = {"n_seeds": 110, "arrowheads": True}
fvfviz.plot_panels([
    {"mesh": mesh, "field": "V1", "title": r"$V_1$ (toroidal)", "clim": v_lim, "show_bar": False,
     **arrows},
    {"mesh": mesh, "field": "V2", "title": r"$V_2$ (poloidal)", "clim": v_lim, "show_bar": False,
     **arrows},
    {"mesh": mesh, "field": "s V2", "clim": v_lim, **arrows,
     "title": r"$s V_2$, $s = 1 + \frac{1}{2}\cos u$ ($u$: angle about $z$)"},
    {"mesh": both, "field": "[V1,V2]", "clim": b_lim, "streamlines": False,
     "title": rf"mean $|[V_1, V_2]| = {sci(fine)}$ (paper: $10^{{-8}}$)", "show_bar": False},
    {"mesh": out, "field": "[V1,sV2]", "clim": b_lim,
     "title": rf"mean $|[V_1, sV_2]| = {sci(area_mean(tri, b13))}$",
     "show_bar": False, **arrows},
    {"mesh": mesh, "field": "closed", "clim": b_lim,
     "title": r"closed form $V_1(s)\,V_2 = -\frac{1}{2}\sin(u)\,V_2$",
     "bar_title": "norm", **arrows},
], fvfviz.figure_path("fig03_torus_lie_bracket.png"), camera_position=cam, rows=2,
   panel_size=(640, 500))
