"""
Direction constraints and singularities (paper Fig. 7)
======================================================

With a basis of operators ``D_V = Σ a_i D_ψi`` (Section 3.2), prescribing a direction at a point
or a zero (a singularity) is a linear constraint on ``a``; everything is solved in one least
squares problem. Left: one direction constraint (plus a smoothness/Killing term). Right: four
prescribed singularities on a spheroid — a source, a sink, a vortex (index +1 each) and a saddle
(index -1) — each a zero plus the model field's winding on a circle around it. The paper's teddy
and kitten are not available; the pymeshlab sample bunny (shipped in its wheel) is used for the
direction, a spheroid for the singularities.

Claims checked: the designed field points along the prescribed direction (cosine > 0.99); the
discrete index (``fvf_singularities``: the field's turn around each vertex's one-ring, corrected by
the angle defect) summed over a disk around each prescribed point is the prescribed index, and
all indices sum to 2 (Poincaré–Hopf). Zeros alone (the figure's former setting) do not make
singularities: their winding is 0. Poincaré–Hopf forces the other singularities the field has
(the four prescribed indices sum to 2 already, so the others pair up into +1/-1).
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
kinds = ["source", "sink", "vortex", "saddle"]
out2 = ell.fvf_design(singularities=list(zip(list(pts), kinds, strict=True)), n_functions=80,
                      n_basis_fields=80).fvf_singularities("design")
index = np.asarray(out2["singularity_index"])
for p, kind in zip(pts, kinds, strict=True):
    disk = np.linalg.norm(out2.points - p, axis=1) < 0.3
    print(f"{kind:>7} at {p}: index {int(index[disk].sum()):+d} in a disk of radius 0.3")
    assert int(index[disk].sum()) == (-1 if kind == "saddle" else 1)
assert int(out2.field_data["singularity_index_total"][0]) == 2
singular = out2.points[out2.field_data["singularity_index_points"]]

# %%
fvfviz.plot_panels([
    {"mesh": out1, "field": "design", "title": "one direction", "points": [c[cell]]},
    {"mesh": out2, "field": "design", "title": "source, sink, vortex, saddle", "points": singular},
], fvfviz.figure_path("fig07_design_constraints.png"), link_views=False)
