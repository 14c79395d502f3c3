"""
Joint design on two shapes coupled by a functional map (paper Fig. 12)
======================================================================

Two meshes of one shape (different connectivity) each get a few direction constraints. Designed
separately, the fields disagree; designed jointly with the coupling ``‖D_2 C - C D_1‖`` (C the
functional map of the correspondence, Section 5.3) they agree. As in the paper, V1 is transported
to the second shape and the angle to V2 is measured on every face (histogram). The camel poses of
``../shared/meshes`` are not used: one of them carries a separate tiny tetrahedron glued to the
body along two edges (``fvf_repair`` cuts it off as a second component), which a functional map
between the poses does not expect; two differently meshed copies of a deformed sphere stand in.

Claim checked: the mean angle of the joint design is below half that of the separate designs.
"""

# %%
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy.spatial import cKDTree

import fvfviz
from fvfviz import datasets
from fvfviz.core import metrics


def deform(p: np.ndarray) -> np.ndarray:
    return p * [1.3, 1.0, 0.8] + 0.15 * np.sin(2 * p[:, [1, 2, 0]])


M1 = datasets.sphere(4)
M1.points = deform(np.asarray(M1.points))
M2 = datasets.ellipsoid(1.0, 1.0, nu=64, nz=40)
M2.points = deform(np.asarray(M2.points))
c12 = cKDTree(M2.points).query(M1.points)[1]  # each point of M1 -> a point of M2

rng = np.random.default_rng(0)
# conflicting constraints: a rotation about (1, 1, 0) on M1, about (0, 1, 1) on M2
cons = []
for mesh, axis in ((M1, [1.0, 1.0, 0.0]), (M2, [0.0, 1.0, 1.0])):
    c = np.asarray(mesh.cell_centers().points)
    cells = rng.choice(mesh.n_cells, 4, replace=False)
    cons.append({"directions": [(int(k), np.cross(axis, c[k])) for k in cells], "killing": 1.0})
kw = {"n_functions": 49, "n_basis_fields": 60}
sep = [m.fvf_design(**c, **kw) for m, c in zip((M1, M2), cons, strict=True)]
joint = fvfviz.joint_design([M1, M2], cons, [(0, 1, c12, 1.0)], **kw)


def angles(pair: list) -> np.ndarray:
    V1to2 = pair[0].fvf_transport(pair[1], "design", correspondence=c12, **kw)["transported"]
    return metrics.angles_deg(V1to2, pair[1]["design"])


a_sep, a_joint = angles(sep), angles(joint)
print(f"mean angle: separate {np.nanmean(a_sep):.1f}°, joint {np.nanmean(a_joint):.1f}°")
assert np.nanmean(a_joint) < 0.5 * np.nanmean(a_sep)

# %%
fig, ax = plt.subplots(figsize=(4, 3))
bins = np.linspace(0, 180, 37)
ax.hist(a_sep[~np.isnan(a_sep)], bins=bins, alpha=0.6, label="separate")
ax.hist(a_joint[~np.isnan(a_joint)], bins=bins, alpha=0.6, label="joint")
ax.set_xlabel("angle between transported V1 and V2 (degrees)")
ax.set_ylabel("faces")
ax.legend()
fig.tight_layout()
fig.savefig(fvfviz.figure_path("fig12_angle_histogram.png"), dpi=100)

fvfviz.plot_panels([
    {"mesh": sep[0], "field": "design", "title": "separate: M1"},
    {"mesh": sep[1], "field": "design", "title": "separate: M2"},
    {"mesh": joint[0], "field": "design", "title": "joint: M1"},
    {"mesh": joint[1], "field": "design", "title": "joint: M2"},
], fvfviz.figure_path("fig12_joint_design.png"))
