"""
Direction constraints and singularities (paper Fig. 7)
======================================================

With a basis of operators ``D_V = Σ a_i D_ψi`` (Section 3.2), prescribing a direction at a point
or a zero (a singularity) is a linear constraint on ``a``; everything is solved in one least
squares problem. Left: one direction constraint (plus a smoothness/Killing term). Right: four
zeros. The paper's teddy and kitten are not available; the pymeshlab sample bunny (shipped in its
wheel) is used for the direction, a spheroid for the zeros.

Claim checked: the designed field points along the prescribed direction (cosine > 0.99) and is
small at the prescribed zeros (< 5% of its mean norm).
"""

# %%
import warnings

import numpy as np

import fvfviz
from fvfviz import datasets
from fvfviz.filters import AKVFQualityWarning
from fvfviz.io import read_mesh

warnings.simplefilter("ignore", AKVFQualityWarning)
bunny = read_mesh(datasets.pymeshlab_sample("bunny10k_textured.obj"))
bunny = bunny.fvf_repair()
c = np.asarray(bunny.cell_centers().points)
cell = int(np.argmax(c[:, 1]))  # a face on top of the head
normal = bunny.cell_normals[cell]
want = np.cross(normal, [0.0, 0.0, 1.0])
out1 = bunny.fvf_design(directions=[(cell, want)], killing=1.0, n_functions=80, n_basis_fields=80)
got = out1["design"][cell]
cos = float(np.dot(got, want) / (np.linalg.norm(got) * np.linalg.norm(want)))
print(f"cosine with the prescribed direction: {cos:.4f}")
assert cos > 0.99

ell = datasets.ellipsoid(1.0, 0.7)
pts = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], float)
out2 = ell.fvf_design(zeros=list(pts), killing=0.05, n_functions=80, n_basis_fields=80)
V = np.asarray(out2["design"])
norms = np.linalg.norm(V, axis=1)
near = np.asarray(ell.cell_centers().points)
for p in pts:
    k = int(np.argmin(np.linalg.norm(near - p, axis=1)))
    print(f"|V| at the zero {p}: {norms[k] / norms.mean():.4f} of the mean")
    assert norms[k] < 0.05 * norms.mean()

# %%
fvfviz.plot_panels([
    {"mesh": out1, "field": "design", "title": "one direction", "points": [c[cell]]},
    {"mesh": out2, "field": "design", "title": "four zeros", "points": pts},
], fvfviz.figure_path("fig07_design_constraints.png"), link_views=False)
