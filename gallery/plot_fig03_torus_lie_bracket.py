"""
Commuting fields on the torus and the Lie bracket (paper Fig. 3)
================================================================

The toroidal rotation V1 and the poloidal coordinate field V2 commute: ``[V1, V2] = 0``.
Scaling V2 by a function s that varies along V1 gives ``[V1, s V2] = V1(s) V2``, parallel to V2.
Brackets are commutators of operators, ``D_1 D_2 - D_2 D_1`` (Eq. 5), projected back on the
basis operators.

Claim checked: ``|[V1, V2]| ≤ 1% of |[V1, s V2]|`` and ``[V1, s V2] ∥ V2`` (cosine with the
closed form ``-0.5 sin(u) V2`` above 0.95). The paper reports an average norm of 1e-8 for
fields given exactly in its basis; here the fields are sampled analytically and projected, so
the residual is the O(h) projection error (1.1% at 96×48, 0.6% at 128×64).
"""

# %%
import numpy as np

import fvfviz
from fvfviz import datasets
from fvfviz._bridge import bridge
from fvfviz.core import dec, metrics

R, r = 1.0, 0.4
mesh = datasets.torus(128, 64, R=R, r=r)
tri = bridge(mesh).tri
c = mesh.cell_centers().points
u = np.arctan2(c[:, 1], c[:, 0])
w = np.arctan2(c[:, 2], np.hypot(c[:, 0], c[:, 1]) - R)
V1 = dec.tangent_part(tri, np.stack([-c[:, 1], c[:, 0], 0 * u], 1))[0]
V2 = dec.tangent_part(tri, r * np.stack([-np.sin(w) * np.cos(u), -np.sin(w) * np.sin(u),
                                         np.cos(w)], 1))[0]
s = 1.0 + 0.5 * np.cos(u)
mesh.cell_data["V1"], mesh.cell_data["V2"], mesh.cell_data["s V2"] = V1, V2, s[:, None] * V2
kw = {"n_functions": 150, "n_basis_fields": 150}
b12 = mesh.fvf_lie_bracket("V1", "V2", name="[V1,V2]", **kw)["[V1,V2]"]
out = mesh.fvf_lie_bracket("V1", "s V2", name="[V1,sV2]", **kw)
b13 = out["[V1,sV2]"]
ratio = metrics.l2_norm(tri, b12) / metrics.l2_norm(tri, b13)
parallel = metrics.cosine(tri, b13, (-0.5 * np.sin(u))[:, None] * V2)
print(f"|[V1,V2]| / |[V1,sV2]| = {ratio:.4f};  cos([V1,sV2], V1(s) V2) = {parallel:.4f}")
assert ratio <= 0.01
assert parallel > 0.95

# %%
out.cell_data["s"] = s
fvfviz.plot_panels([
    {"mesh": mesh, "field": "V1", "title": "V1 (toroidal)", "n_seeds": 80},
    {"mesh": mesh, "field": "V2", "title": "V2 (poloidal)", "n_seeds": 80},
    {"mesh": out, "scalars": "s", "title": "s"},
    {"mesh": out, "field": "[V1,sV2]", "title": "[V1, s V2]", "n_seeds": 80},
], fvfviz.figure_path("fig03_torus_lie_bracket.png"), camera_position=[(3, -3, 3), (0, 0, 0),
                                                                          (0, 0, 1)])
