"""
Symmetrizing a function with the kernel of an AKVF (paper Fig. 10)
==================================================================

A function is invariant under the flow of V exactly when ``D_V f = 0``; for an (approximate)
Killing field the numerical kernel of ``D_V`` spans the functions that respect the symmetry.
Projecting an indicator function on it symmetrizes it (Section 5.2).

Claim checked: under the same flow (t = 2) the symmetrized function changes by less than 5%
and at least 20 times less than the original indicator (which is not invariant at all). The
remainder is the numerical kernel's tolerance: its vectors have ``‖D v‖ ≤ 0.02 σ_max``.
"""

# %%
import numpy as np

import fvfviz
from fvfviz import datasets
from fvfviz.core import shapes

mesh = datasets.vase()
mesh.points = mesh.points @ shapes.random_rotation(8).T
out = mesh.fvf_akvf(1)
axis_pt = np.asarray(out.points)
f = (np.linalg.norm(axis_pt - axis_pt[np.argmax(axis_pt[:, 0])], axis=1) < 0.5).astype(float)
out.point_data["f"] = f
sym = out.fvf_symmetrize("f", field="akvf_0")
print("kernel dimension:", int(sym.field_data["symmetrized_kernel_dim"][0]))
moved_sym = sym.fvf_flow("symmetrized", 2.0, field="akvf_0")["fvf_flow"]
moved_f = sym.fvf_flow("f", 2.0, field="akvf_0")["fvf_flow"]
s = np.asarray(sym["symmetrized"])
change_sym = np.linalg.norm(moved_sym - s) / np.linalg.norm(s)
proj = sym.fvf_flow("f", 0.0, field="akvf_0")["fvf_flow"]  # f projected on the basis
change_f = np.linalg.norm(moved_f - proj) / np.linalg.norm(proj)
print(f"relative change under the flow: symmetrized {change_sym:.4f}, original {change_f:.3f}")
assert change_sym < 0.05 and change_f > 20 * change_sym

# %%
fvfviz.plot_panels([
    {"mesh": out, "field": "akvf_0", "title": "AKVF V"},
    {"mesh": sym, "scalars": "f", "title": "f"},
    {"mesh": sym, "scalars": "symmetrized", "title": "sym(f)"},
], fvfviz.figure_path("fig10_symmetrize.png"))
